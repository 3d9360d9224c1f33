"""The records of an MCAP file as the runtime writes them (``docs/run-log.md``): every message by topic
and the metadata, read up to the first record that is cut or does not decode, with what was wrong;
whether the runtime finalised the file. :mod:`parapose.run.log` makes the run's arrays of them."""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import RunLogError

__all__ = ["MCAP_MAGIC", "METADATA_NAME", "LogRecords", "log_is_finalised", "read_records"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes every MCAP file starts (and ends) with."""
METADATA_NAME = "parapose.run"
"""The metadata record the runtime writes (period, mode, controller, tracker latency, ...)."""


@dataclass
class LogRecords:
    """The records of a file, as read: messages by topic (log time ns, JSON bytes), the metadata
    record's keys, what was wrong and the code of the worst."""

    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    problem_code: str | None = None


def log_is_finalised(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` ends with the MCAP magic, i.e. the runtime finalised it (summary and footer): a
    log the run's process could not finish (``kill -9``, power loss) does not. Reads 8 bytes."""
    try:
        with open(path, "rb") as stream:
            size = stream.seek(0, os.SEEK_END)
            if size < 2 * len(MCAP_MAGIC):
                return False
            stream.seek(size - len(MCAP_MAGIC))
            return stream.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return False


_FOOTER_BYTES = 1 + 8 + 8 + 8 + 4
"""The footer record: opcode, length, summary start, summary offset start, summary CRC."""


def _summary_problem(data: bytes) -> str | None:
    """The footer's summary CRC against the summary section's bytes (the Python reader does not check
    it); None when it matches or the writer wrote none."""
    import struct
    import zlib

    end = len(data) - len(MCAP_MAGIC)
    footer = data[end - _FOOTER_BYTES : end]
    if len(footer) != _FOOTER_BYTES or footer[0] != 0x02:
        return "the footer does not decode; the summary was not checked"
    summary_start, _, crc = struct.unpack("<QQI", footer[9:])
    if summary_start == 0 or crc == 0:
        return None
    if summary_start > end - _FOOTER_BYTES:
        return f"the footer points to a summary at byte {summary_start}, beyond the file"
    if zlib.crc32(data[summary_start : end - 4]) != crc:
        return (
            "the summary section (indexes, statistics) is damaged: its CRC does not match; "
            "the messages were read without it"
        )
    return None


def read_records(path: Path) -> LogRecords:
    """Every message (by topic: log time, data) and the metadata, up to the first record that is cut or
    does not decode (a chunk's CRC, the data section's CRC), with what was wrong in ``problems``.

    The file is read once into memory and the ``mcap`` package's reader parses it from there: a
    :class:`io.BytesIO` never returns more than what is left of it, so a record length damaged into
    terabytes reads the rest of the file (and fails to decode) instead of allocating."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, DataEnd, Footer, Message, Metadata
    from mcap.stream_reader import StreamReader

    try:
        with path.open("rb") as file:
            data = file.read()
    except FileNotFoundError:
        raise RunLogError(
            f"{path}: no such file; give the MCAP log the run wrote", code="missing_file"
        ) from None
    except OSError as error:
        raise RunLogError(f"{path}: cannot open ({error.strerror})", code="missing_file") from None
    raw = LogRecords()
    magic = data[: len(MCAP_MAGIC)]
    if magic != MCAP_MAGIC:
        what = "an empty file" if not magic else f"starts with {magic[:8]!r}"
        raise RunLogError(
            f"{path}: not an MCAP file ({what}); give the .mcap log written by the runtime",
            code="not_mcap",
        )
    size = len(data)
    stream = io.BytesIO(data)
    topics: dict[int, str] = {}
    records: Iterator[Any] = StreamReader(stream, validate_crcs=True).records
    footer = data_end = False
    try:
        for record in records:
            if isinstance(record, Message):
                topic = topics.get(record.channel_id)
                if topic is None:
                    raise ValueError(f"a message on channel {record.channel_id}, which no record declared")
                raw.messages.setdefault(topic, []).append((record.log_time, record.data))
            elif isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Metadata) and record.name == METADATA_NAME:
                raw.metadata = {str(k): str(v) for k, v in record.metadata.items()}
            elif isinstance(record, DataEnd):
                data_end = True
            elif isinstance(record, Footer):
                footer = True
    except Exception as error:  # the mcap package's parser on damaged bytes: struct.error, EndOfFile, ...
        # A length of 2**63 or more: BytesIO.read refuses it (OverflowError) where a read of the rest of
        # the file would leave the reader at its end, which is where the decoding then fails.
        at = size if isinstance(error, OverflowError) else stream.tell()
        if data_end:
            what = "ends inside" if at >= size else f"does not decode at byte {at} of {size} in"
            raw.problems.append(
                f"the file {what} its summary section (indexes and statistics, after the last message); "
                "every message was read"
            )
            raw.problem_code = "truncated_log" if at >= size else "corrupt_log"
        elif isinstance(error, EndOfFile) or at >= size:
            raw.problems.append(
                f"the file ends inside a record at byte {size} (truncated: the run or the copy was cut); "
                "read up to the last whole record"
            )
            raw.problem_code = "truncated_log"
        else:
            raw.problems.append(
                f"a record before byte {at} of {size} does not decode ({type(error).__name__}: {error}); "
                "read up to it"
            )
            raw.problem_code = "corrupt_log"
    if not footer and not raw.problems:
        raw.problems.append("the file ends before its footer (truncated: the run or the copy was cut)")
        raw.problem_code = "truncated_log"
    if footer:
        summary = _summary_problem(data)
        if summary is not None:
            raw.problems.append(summary)
            raw.problem_code = raw.problem_code or "corrupt_log"
    return raw
