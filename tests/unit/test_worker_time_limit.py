"""The chunk time limit's exception, raised inside a call that wraps it, is still the time limit."""

from billiard.exceptions import SoftTimeLimitExceeded

from worker.tasks import _raised_by


def _wrapped() -> Exception:
    try:
        try:
            raise SoftTimeLimitExceeded()
        except SoftTimeLimitExceeded as inner:
            raise RuntimeError("database write interrupted") from inner
    except RuntimeError as outer:
        return outer


def test_a_wrapped_soft_time_limit_is_recognised():
    assert _raised_by(SoftTimeLimitExceeded(), SoftTimeLimitExceeded)
    assert _raised_by(_wrapped(), SoftTimeLimitExceeded)
    assert not _raised_by(ValueError("bad"), SoftTimeLimitExceeded)
