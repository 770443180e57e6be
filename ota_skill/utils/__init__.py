"""Plumbing every layer shares: atomic file writes (`files`) and the command lines' one-line errors (`cli`)."""
