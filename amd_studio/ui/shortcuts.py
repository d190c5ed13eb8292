"""Every action of the studio: its menu text and keys. The README's table is made from this."""

from __future__ import annotations

SHORTCUTS: dict[str, tuple[str, tuple[str, ...]]] = {
    # File
    "new": ("&New project", ("Ctrl+N",)),
    "open": ("&Open project…", ("Ctrl+O",)),
    "save": ("&Save", ("Ctrl+S",)),
    "save_as": ("Save &as…", ("Ctrl+Shift+S",)),
    "import_bvh": ("&Import BVH clip as a locked segment…", ("Ctrl+I",)),
    "export_bvh": ("&Export motion (BVH, glTF, FBX, NPY)…", ("Ctrl+E",)),
    "export_selected_bvh": ("Export selected segment…", ("Ctrl+Shift+E",)),
    "export_npy": ("Export &NPY (joints and features)…", ("Ctrl+Alt+E",)),
    "quit": ("&Quit", ("Ctrl+Q",)),
    # Edit (undo and redo come from the undo stack; listed here for the table)
    "undo": ("Undo", ("Ctrl+Z",)),
    "redo": ("Redo", ("Ctrl+Shift+Z", "Ctrl+Y")),
    # Segment
    "add_segment": ("&Add segment at the end", ("Shift+A",)),
    "insert_segment": ("&Insert segment before the selected", ("Shift+I",)),
    "duplicate_segment": ("&Duplicate segment", ("Shift+D",)),
    "delete_segment": ("De&lete segment", ("Delete",)),
    "edit_prompt": ("Edit &prompt", ("F2",)),
    "move_left": ("Move segment &earlier", ("Alt+Left",)),
    "move_right": ("Move segment &later", ("Alt+Right",)),
    "toggle_lock": ("Lock / unlock segment", ("L",)),
    "auto_duration": ("Duration from the predictor (auto)", ("Alt+D",)),
    "previous_take": ("Previous take", ("[",)),
    "next_take": ("Next take", ("]",)),
    # Generate
    "generate_all": ("Generate &all", ("Ctrl+G",)),
    "generate_from": ("Generate from the selected segment &on", ("Ctrl+Shift+G",)),
    "regenerate": ("&Regenerate selected (previous held)", ("Ctrl+R",)),
    "refresh_stale": ("Refresh &stale segments", ("Ctrl+Shift+R",)),
    "cancel": ("&Cancel generation", ("Escape",)),
    # Playback
    "play_pause": ("&Play / pause", ("Space",)),
    "step_back": ("Step one frame back", ("Left",)),
    "step_forward": ("Step one frame forward", ("Right",)),
    "previous_segment": ("Previous segment", ("Up", "PgUp")),
    "next_segment": ("Next segment", ("Down", "PgDown")),
    "go_start": ("Go to start", ("Home",)),
    "go_end": ("Go to end", ("End",)),
    "cycle_loop": ("Loop: off / all / segment / A-B", ("Ctrl+L",)),
    "set_loop_a": ("Set loop start A at the playhead", ("Alt+A",)),
    "set_loop_b": ("Set loop end B at the playhead", ("Alt+B",)),
    "slower": ("Slower", ("-",)),
    "faster": ("Faster", ("+", "=")),
    "normal_speed": ("Normal speed", ("1",)),
    # View
    "follow": ("&Follow the character", ("F",)),
    "reset_view": ("&Reset view", ("R",)),
    "fit_timeline": ("Timeline: fit &all", ("Shift+Z",)),
    "zoom_to_selection": ("Timeline: &zoom to the selection", ("Z",)),
    "show_grid": ("Show ground grid", ()),
    "show_shadow": ("Show shadow", ()),
    "show_path": ("Show root path", ()),
    "show_contacts": ("Show foot contacts", ()),
    "show_preview": ("Show live preview while generating", ()),
    "foot_lock": ("Lock feet on contact (view and exports)", ()),
    # the digits alone belong to playback ("1": normal speed), so the views take Ctrl
    "view_front": ("Front view", ("Ctrl+1",)),
    "view_side": ("Side view", ("Ctrl+2",)),
    "view_top": ("Top view", ("Ctrl+3",)),
    "view_free": ("Free orbit camera", ("Ctrl+0",)),
    "onion_skin": ("&Onion skin", ("O",)),
    "onion_settings": ("Onion skin settings…", ()),
    "frame_counter": ("Frame counter", ()),
    "record_turntable": ("Record &turntable (MP4, GIF)…", ()),
    # Help
    "shortcuts": ("&Keyboard shortcuts", ("F1",)),
}


def markdown_table() -> str:
    lines = ["| Keys | Action |", "| --- | --- |"]
    for text, keys in SHORTCUTS.values():
        if keys:
            shown = ", ".join(f"`{key}`" for key in keys)
            lines.append(f"| {shown} | {text.replace('&', '').rstrip('…')} |")
    return "\n".join(lines)
