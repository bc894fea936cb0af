"""First start: make a lab and an admin so the embedded default is a one-command start.

``shaftlab serve`` calls :func:`first_run` after migrating. When the database has no lab yet it
creates lab ``default``, user ``admin`` with a random one-time password, and an admin API key
with every scope, commits, and prints the password and key once. Only their hashes are stored, so
they cannot be shown again; a lost key is replaced with ``shaftlab create-api-key``.

For containers the credentials may come from the environment instead (nothing is printed for a
value that was given): ``SHAFTLAB_ADMIN_PASSWORD`` (at least 10 characters), and optionally
``SHAFTLAB_ADMIN_USERNAME``, ``SHAFTLAB_ADMIN_LAB`` and ``SHAFTLAB_ADMIN_API_KEY`` (a key of the form
``slk_<12 hex>_<secret>``, e.g. from ``python -c "from app.core.security import generate_api_key as
g; print(g()[0])"``).
"""

from __future__ import annotations

import os
import secrets
import sys
from dataclasses import dataclass
from typing import TextIO

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.core.security import parse_api_key, sha256_hex
from app.labs import service
from app.labs.models import SCOPES, ApiKey, Lab

ENV_PASSWORD = "SHAFTLAB_ADMIN_PASSWORD"
ENV_USERNAME = "SHAFTLAB_ADMIN_USERNAME"
ENV_LAB = "SHAFTLAB_ADMIN_LAB"
ENV_API_KEY = "SHAFTLAB_ADMIN_API_KEY"


@dataclass(frozen=True)
class FirstRunResult:
    lab_name: str
    username: str
    password: str | None   # None when it came from the environment
    api_key: str | None    # None when it came from the environment


def first_run(session: Session, *, environ: dict[str, str] | None = None, out: TextIO | None = None) -> FirstRunResult | None:
    """Create the first lab, admin user and admin key if there is no lab; commit and print them.

    Returns None (and prints nothing) when a lab already exists, including when another process
    starting at the same moment won the race.

    Raises
    ------
    service.IdentityError
        An environment value is unusable (names the variable).
    """
    env = os.environ if environ is None else environ
    if session.scalar(select(Lab.id).limit(1)) is not None:
        return None
    lab_name = env.get(ENV_LAB) or "default"
    username = env.get(ENV_USERNAME) or "admin"
    given_password = env.get(ENV_PASSWORD) or None
    given_key = env.get(ENV_API_KEY) or None
    if given_key is not None and parse_api_key(given_key) is None:
        raise service.IdentityError(ENV_API_KEY, "must look like slk_<12 hex digits>_<secret>")
    password = given_password or secrets.token_urlsafe(15)
    try:
        service.check_password_strength(password)
    except service.IdentityError as exc:
        raise service.IdentityError(ENV_PASSWORD, exc.reason) from exc

    try:
        lab = service.create_lab(session, lab_name)
        user = service.create_user(session, lab.id, username, password, "admin")
        key, plaintext = service.create_api_key(session, lab.id, SCOPES, "admin", "first-run admin key",
                                                created_by_user_id=user.id)
        if given_key is not None:
            key.prefix, key.key_hash, plaintext = parse_api_key(given_key), sha256_hex(given_key), given_key
        session.flush()
        session.commit()
    except (IntegrityError, service.ConflictError):
        session.rollback()
        if session.scalar(select(Lab.id).limit(1)) is not None:
            return None
        raise
    result = FirstRunResult(lab_name=lab.name, username=user.username,
                            password=None if given_password else password,
                            api_key=None if given_key else plaintext)
    _announce(result, key, out or sys.stdout)
    return result


def _announce(result: FirstRunResult, key: ApiKey, out: TextIO) -> None:
    bar = "=" * 72
    lines = [
        bar,
        "ShaftLab first run: created lab, admin user and admin API key.",
        "Shown ONCE - only hashes are stored. Save them now.",
        "",
        f"  lab:       {result.lab_name}",
        f"  username:  {result.username}",
        f"  password:  {result.password if result.password else '(from ' + ENV_PASSWORD + ')'}",
        f"  API key:   {result.api_key if result.api_key else '(from ' + ENV_API_KEY + ')'}",
        f"             (prefix {key.prefix}; use as 'Authorization: Bearer <key>')",
        "",
        "More keys and users: shaftlab create-api-key --lab NAME / shaftlab create-user.",
        bar,
    ]
    out.write("\n".join(lines) + "\n")
    out.flush()
