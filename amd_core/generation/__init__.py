"""Generation of timelines of prompts with a trained AMD checkpoint, and the compound baselines."""
