"""Shaft library: shafts, their tags and immutable EI measurement sets (issue 3)."""
