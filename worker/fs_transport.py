"""kombu's filesystem transport with atomic message files (the embedded default's broker).

kombu 5.7's ``filesystem`` channel creates a message file in the queue folder and then writes it,
while consumers in other processes list the folder and read files without taking the writer's
lock. A consumer that lists the folder between the two reads an empty file, and the resulting
``JSONDecodeError`` is an "unrecoverable error" that stops the worker's consumer (seen in the
jobs kill -9 test when the reaper published while the worker polled). Here a message is written
to a staging folder and renamed into the queue folder, which is atomic on POSIX, so a consumer
only ever sees whole messages; a file that still cannot be decoded (written by another program)
is set aside in ``<queue>/corrupt`` instead of stopping the worker.

Registered as the kombu transport alias ``shaftlabfs`` by :mod:`worker.celery_app`, which maps
``filesystem://`` to it.
"""

from __future__ import annotations

import logging
import os
import uuid
from queue import Empty
from time import monotonic

from kombu.exceptions import ChannelError
from kombu.transport import filesystem
from kombu.utils.encoding import bytes_to_str, str_to_bytes
from kombu.utils.json import dumps, loads

log = logging.getLogger("shaftlab.fs_transport")


class Channel(filesystem.Channel):
    def _staging_folder(self) -> str:
        folder = self.transport_options.get("staging_folder") or os.path.join(self.data_folder_out, ".staging")
        os.makedirs(folder, exist_ok=True)
        return folder

    def _taken_folder(self) -> str:
        folder = self.transport_options.get("taken_folder") or os.path.join(self.data_folder_in, ".taken")
        os.makedirs(folder, exist_ok=True)
        return folder

    def _put(self, queue, payload, **kwargs):
        """Write the message beside the queue folder, then rename it in (atomic)."""
        name = f"{int(round(monotonic() * 1000))}_{uuid.uuid4()}.{queue}.msg"
        staging = os.path.join(self._staging_folder(), name)
        try:
            with open(staging, "wb") as f:
                f.write(str_to_bytes(dumps(payload)))
                f.flush()
                os.fsync(f.fileno())
            os.replace(staging, os.path.join(self.data_folder_out, name))
        except OSError as exc:
            raise ChannelError(f"Cannot add file {name!r} to directory") from exc

    def _get(self, queue):
        """The oldest whole message of ``queue``; an undecodable file is set aside, not fatal."""
        wanted = f"{queue}.msg"
        for filename in sorted(os.listdir(self.data_folder_in)):
            if filename.partition(".")[2] != wanted:
                continue
            taken = os.path.join(self._taken_folder(), f"{uuid.uuid4().hex}-{filename}")
            try:
                # A rename within one filesystem: exactly one consumer wins the message.
                os.rename(os.path.join(self.data_folder_in, filename), taken)
            except OSError:
                continue
            try:
                with open(taken, "rb") as f:
                    payload = f.read()
                message = loads(bytes_to_str(payload))
            except (OSError, ValueError) as exc:
                corrupt = os.path.join(self._taken_folder(), "..", "corrupt")
                os.makedirs(corrupt, exist_ok=True)
                os.replace(taken, os.path.join(corrupt, filename))
                log.error("set aside undecodable message file %s (%s)", filename, exc)
                continue
            os.remove(taken)
            return message
        raise Empty()


class Transport(filesystem.Transport):
    Channel = Channel
