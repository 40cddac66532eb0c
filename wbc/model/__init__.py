"""Robot descriptions (``robots/<name>.toml``) and their Pinocchio models."""
