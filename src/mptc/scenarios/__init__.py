"""Scenario files: the schema, the built-in files and the loader."""
