"""Application layer: configuration, wiring a walk, outputs, the CLI."""
