"""The embedded broker (worker/fs_transport.py): whole messages only, each once, across processes.

kombu's stock filesystem channel lets a consumer read a message file the producer has created but
not yet written; a stress run while writing this (one producer, one busy consumer, 3000 messages of
20 kB) lost 39 messages to ``JSONDecodeError``, which also stops a Celery consumer, and a jobs
kill -9 test hit it once. The race is timing-dependent, so this test is a property check of the
replacement (every message delivered exactly once with producers and a consumer in separate
processes), not a reproduction of the stock failure.
"""

from __future__ import annotations

import multiprocessing as mp
import time

import kombu
from kombu.transport import TRANSPORT_ALIASES

# As worker/celery_app.py registers it (without building a Celery app here).
TRANSPORT_ALIASES.setdefault("shaftlabfs", "worker.fs_transport:Transport")

N_MESSAGES = 1500


def _options(folder) -> dict:
    return {"data_folder_in": str(folder / "m"), "data_folder_out": str(folder / "m"),
            "control_folder": str(folder / "c"), "staging_folder": str(folder / "s"),
            "taken_folder": str(folder / "t")}


def _produce(options: dict, start: int, count: int) -> None:
    with kombu.Connection("shaftlabfs://", transport_options=options) as conn:
        producer = conn.Producer()
        for i in range(start, start + count):
            producer.publish({"i": i, "pad": "x" * 20_000}, routing_key="q")


def _consume(options: dict, out) -> None:
    seen, errors = [], 0
    with kombu.Connection("shaftlabfs://", transport_options=options) as conn:
        channel = conn.channel()
        deadline = time.monotonic() + 60
        while len(seen) < N_MESSAGES and time.monotonic() < deadline:
            try:
                message = channel.basic_get("q", no_ack=True)
            except Exception:
                errors += 1
                continue
            if message is not None:
                seen.append(message.decode()["i"])
    out.put((seen, errors))


def _prepare(tmp_path) -> dict:
    for name in ("m", "c"):
        (tmp_path / name).mkdir()
    options = _options(tmp_path)
    with kombu.Connection("shaftlabfs://", transport_options=options) as conn:
        kombu.Queue("q", routing_key="q")(conn.channel()).declare()
    return options


def test_two_producers_and_a_consumer_in_other_processes_lose_nothing(tmp_path):
    options = _prepare(tmp_path)
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    consumer = ctx.Process(target=_consume, args=(options, out))
    consumer.start()
    half = N_MESSAGES // 2
    producers = [ctx.Process(target=_produce, args=(options, 0, half)),
                 ctx.Process(target=_produce, args=(options, half, N_MESSAGES - half))]
    for p in producers:
        p.start()
    for p in producers:
        p.join(60)
    seen, errors = out.get(timeout=90)
    consumer.join(10)
    assert errors == 0
    assert sorted(seen) == list(range(N_MESSAGES))  # every message once


def test_an_undecodable_file_is_set_aside_not_fatal(tmp_path):
    options = _prepare(tmp_path)
    (tmp_path / "m" / "0_garbage.q.msg").write_bytes(b"\x00not json")
    _produce(options, 7, 1)
    with kombu.Connection("shaftlabfs://", transport_options=options) as conn:
        message = conn.channel().basic_get("q", no_ack=True)
    assert message is not None and message.decode()["i"] == 7
    assert [p.name for p in (tmp_path / "corrupt").iterdir()] == ["0_garbage.q.msg"]
