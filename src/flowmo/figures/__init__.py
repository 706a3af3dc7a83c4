"""Paper-figure helpers (matplotlib); nothing here feeds a model."""
