"""Thin synchronous API over the swing robot, impact and flight models (issue 5)."""
