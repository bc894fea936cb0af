"""Stored lab-test results of measurement sets (issue 3; physics from issue 2)."""
