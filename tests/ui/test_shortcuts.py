"""Every action has a menu entry and its keys, and no two actions share a key."""

from __future__ import annotations

from collections import Counter

from amd_studio.ui.shortcuts import SHORTCUTS, markdown_table


def test_every_listed_action_is_in_the_window_with_its_keys(make_studio):
    window = make_studio()
    for name, (_text, keys) in SHORTCUTS.items():
        action = window.actions_by_name[name]
        assert [sequence.toString() for sequence in action.shortcuts()] == [
            sequence for sequence in (window_keys(key) for key in keys)
        ], name
    menus = {action.objectName() for menu in window.menuBar().findChildren(type(window.recent_menu))
             for action in menu.actions()}
    assert set(SHORTCUTS) <= menus | {"undo", "redo"}


def window_keys(key: str) -> str:
    from PySide6.QtGui import QKeySequence

    return QKeySequence(key).toString()


def test_no_key_triggers_two_actions():
    # Qt silently ignores a key bound twice ("ambiguous shortcut"): it must never happen
    keys = Counter(key for _text, bound in SHORTCUTS.values() for key in bound)
    assert [key for key, count in keys.items() if count > 1] == []


def test_the_readme_table_lists_every_bound_key():
    table = markdown_table()
    for text, keys in SHORTCUTS.values():
        for key in keys:
            assert f"`{key}`" in table
