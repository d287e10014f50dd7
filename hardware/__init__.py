"""Placeholder package; built in a later issue."""
