"""Helpers shared by the subcommands: one-line errors and JSON output."""

from __future__ import annotations

import json
import sys
from typing import Any


def fail(message: str, code: int = 2) -> int:
    """Print one line naming the problem to stderr and return a non-zero exit code."""
    print(f"shaftlab: error: {message}", file=sys.stderr)
    return code


def print_json(obj: Any) -> None:
    """Print exactly one JSON object to stdout."""
    json.dump(obj, sys.stdout, allow_nan=False)
    sys.stdout.write("\n")
