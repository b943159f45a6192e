"""Runs: experiment designs, the folder format, the one chunk runner, the sweep."""
