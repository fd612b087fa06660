"""Command-line tools: pure functions with thin ``main`` wrappers."""
