"""Command-line interface: thin wrappers that parse, call the Python API and print."""
