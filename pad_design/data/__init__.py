"""Package data: the embedded parameter presets."""
