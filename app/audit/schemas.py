"""Response bodies of the audit API."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

# Timestamps leave as UTC with an offset, also when SQLite hands them back naive.
from app.shafts.schemas import UtcDatetime


class AuditEventOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    actor: str
    actor_user_id: int | None
    actor_api_key_id: int | None
    action: str
    resource_type: str
    resource_id: str | None
    details: dict[str, Any]
    created_at: UtcDatetime


class AuditPage(BaseModel):
    items: list[AuditEventOut]
    total: int
    page: int
    page_size: int
