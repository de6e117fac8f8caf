"""Read recordings: raw CDR, deserialized messages, the summary; cut-off files too.

A cut-off file (truncated, or still being written) has no summary: it is scanned record by
record up to its last whole message, also inside the chunk the cut went through.
"""

import glob
import heapq
import itertools
import os
import struct
import sys
from collections import namedtuple

import yaml

from crane_bringup.recording.definitions import import_message_type


RawMessage = namedtuple('RawMessage', 'topic type_name log_time_ns publish_time_ns data')
RawMessage.__doc__ = """One recorded message as stored: CDR bytes and its two times [ns]."""


def mcap_files(path):
    """Return the MCAP files of a recording (a ``.mcap`` file or a rosbag2 folder)."""
    path = os.fspath(path)
    if os.path.isfile(path):
        return [path]
    if not os.path.isdir(path):
        raise FileNotFoundError('recording %s does not exist' % path)
    metadata = os.path.join(path, 'metadata.yaml')
    if os.path.isfile(metadata):
        with open(metadata, encoding='utf-8') as stream:
            info = (yaml.safe_load(stream) or {}).get('rosbag2_bagfile_information', {})
        files = [os.path.join(path, os.path.basename(name))
                 for name in info.get('relative_file_paths', ())]
        files = [name for name in files if name.endswith('.mcap')]
        if files:
            return files
    files = sorted(glob.glob(os.path.join(path, '*.mcap')))
    if not files:
        raise FileNotFoundError('no .mcap file in %s' % path)
    return files


class RecordingError(ValueError):
    """A recording with nothing readable (cut off inside its MCAP header, or no MCAP)."""


#: MCAP record opcodes the cut-off scan needs (MCAP specification, "Records").
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_MCAP_MAGIC = b'\x89MCAP0\r\n'
#: The files a cut-off warning was printed for: (path, size, mtime) (one warning each).
_WARNED = set()


def _complete(file_path):
    """Return True if ``file_path`` ends with a readable MCAP footer and summary."""
    from mcap.reader import make_reader
    try:
        with open(file_path, 'rb') as stream:
            reader = make_reader(stream)
            reader.get_summary()
        return True
    except Exception:  # noqa: BLE001 - any failure to read the end: a cut-off file
        return False


def _split_records(data, start=0):
    """Yield ``(opcode, body, end offset)`` of the whole records in ``data`` from ``start``.

    Stops before a record that ``data`` holds only in part.
    """
    offset = start
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        end = offset + 9 + length
        if end > len(data):
            return
        yield opcode, data[offset + 9:end], end
        offset = end


def _partial_chunk_records(body):
    """Return the whole records at the start of a Chunk record cut off in ``body``.

    The chunk's compressed data are decompressed as a stream (zstd and lz4 frames give
    every byte they can from a prefix), then split into records: the messages written
    before the cut are read, the one the cut went through is not.
    """
    try:
        compression_length, = struct.unpack_from('<I', body, 28)
        name_end = 32 + compression_length
        compression = body[32:name_end].decode('utf-8')
        data = body[name_end + 8:]
        if compression == 'zstd':
            import zstandard
            data = zstandard.ZstdDecompressor().decompressobj().decompress(data)
        elif compression == 'lz4':
            import lz4.frame
            data = lz4.frame.LZ4FrameDecompressor().decompress(data)
        elif compression:
            return []
    except Exception:  # noqa: BLE001 - too little of the chunk to decode anything
        return []
    return [(opcode, record) for opcode, record, _ in _split_records(data)]


def _parse_record(opcode, body):
    """Return the mcap records of one whole record (a chunk: the records it holds)."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import breakup_chunk
    import io

    stream = ReadDataStream(io.BytesIO(body))
    if opcode == _OP_SCHEMA:
        return [Schema.read(stream)]
    if opcode == _OP_CHANNEL:
        return [Channel.read(stream)]
    if opcode == _OP_MESSAGE:
        return [Message.read(stream, len(body))]
    if opcode == _OP_CHUNK:
        return breakup_chunk(Chunk.read(stream), validate_crc=True)
    return []


def _readable_records(data, records, good_end):
    """Yield ``(opcode, body)`` of the whole records, then those of a chunk cut through.

    ``records`` are the whole records after the header (which ends at ``good_end``); the
    scan ends at the footer.  Once they run out, the chunk the cut went through (if the
    last whole record is followed by one) gives the records written before the cut.  The
    caller stops at the first record it cannot parse: then nothing after it is read.
    """
    for opcode, body, end in records:
        if opcode == _OP_FOOTER:
            return
        yield opcode, body
        good_end = end
    if good_end < len(data) and data[good_end] == _OP_CHUNK:
        yield from _partial_chunk_records(data[good_end + 9:])


def _scan_cut_off(file_path, topics):
    """Yield ``(schema, channel, message)`` of a cut-off MCAP file in file order.

    Reads record by record from the start (a cut-off file has no summary to seek by) up
    to the last whole message, also from a chunk the cut went through; then prints one
    warning naming the file, the messages read, the last log time and the bytes lost.
    :raises RecordingError: the file is cut off inside its magic or header record.
    """
    from mcap.records import Channel, Message, Schema

    with open(file_path, 'rb') as stream:
        data = stream.read()
    records = _split_records(data, len(_MCAP_MAGIC))
    header = next(records, None)
    if not data.startswith(_MCAP_MAGIC) or header is None or header[0] != _OP_HEADER:
        raise RecordingError(
            '%s is cut off inside its MCAP header (%d bytes): nothing readable; record '
            'it again' % (file_path, len(data)))
    schemas, channels = {}, {}
    read, last_ns = 0, None
    for opcode, body in _readable_records(data, records, header[2]):
        try:
            inner = _parse_record(opcode, body)
        except Exception:  # noqa: BLE001 - a damaged or cut-off record: the scan ends
            break
        for record in inner:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message) and record.channel_id in channels:
                channel = channels[record.channel_id]
                read, last_ns = read + 1, record.log_time
                if topics is None or channel.topic in topics:
                    yield schemas.get(channel.schema_id), channel, record
    _warn_cut_off(file_path, len(data), read, last_ns)


def _warn_cut_off(file_path, size, read, last_ns):
    """Print the cut-off warning of ``file_path`` once per file version."""
    key = (os.path.abspath(file_path), size, os.path.getmtime(file_path))
    if key in _WARNED:
        return
    _WARNED.add(key)
    print('crane: warning: recording %s is cut off (truncated or still being written): '
          'read %d whole message(s)%s; lost: what was recorded after that (the file '
          'ends inside a record, at byte %d)' % (
              file_path, read, '' if last_ns is None else
              ' up to log time %.9f s' % (last_ns * 1e-9), size),
          file=sys.stderr, flush=True)


def _iter_file(file_path, topics, time_order=True):
    if not _complete(file_path):
        messages = _scan_cut_off(file_path, topics)
        if time_order:
            messages = sorted(messages, key=lambda item: item[2].log_time)
        for schema, channel, message in messages:
            yield message.log_time, message.publish_time, channel.topic, schema, message.data
        return
    from mcap.reader import make_reader
    with open(file_path, 'rb') as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(topics=topics,
                                                             log_time_order=time_order):
            yield message.log_time, message.publish_time, channel.topic, schema, message.data


def iter_records(path, topics, time_order=True):
    """Yield ``(log ns, publish ns, topic, schema, CDR bytes)`` of every file of ``path``.

    Merged by log time over the files (``time_order``), else file after file.
    """
    topics = None if topics is None else list(topics)
    iterators = [_iter_file(name, topics, time_order) for name in mcap_files(path)]
    if len(iterators) == 1:
        return iterators[0]
    if not time_order:
        return itertools.chain(*iterators)
    return heapq.merge(*iterators, key=lambda record: record[0])


def read_raw(path, topics=None, time_order=True):
    """Yield :data:`RawMessage` (topic, type, log/publish time [ns], CDR bytes) in log time.

    ``time_order=False``: in file order.  A cut-off file (truncated, or still being
    written) is read up to its last whole message, with a warning on stderr.
    """
    for log_ns, publish_ns, topic, schema, data in iter_records(path, topics, time_order):
        yield RawMessage(topic, schema.name if schema else '', log_ns, publish_ns, data)


class MessageDecoders:
    """Deserialize CDR: rclpy message classes if importable, else mcap_ros2 dynamic types."""

    def __init__(self, mode):
        """Take the decode mode (:func:`read_messages`' ``decode``)."""
        if mode not in ('auto', 'ros', 'dynamic'):
            raise ValueError("decode must be 'auto', 'ros' or 'dynamic', not %r" % (mode,))
        self.mode = mode
        self._cache = {}
        self._dynamic = None

    def __call__(self, schema, data):
        """Return the message of CDR ``data`` of ``schema``."""
        key = (schema.id, schema.name) if schema is not None else None
        decoder = self._cache.get(key)
        if decoder is None:
            decoder = self._cache[key] = self._make(schema)
        return decoder(data)

    def _make(self, schema):
        if schema is None:
            raise ValueError('message without a schema cannot be decoded')
        if self.mode in ('auto', 'ros'):
            try:
                from rclpy.serialization import deserialize_message
                msg_class = import_message_type(schema.name)
                return lambda data: deserialize_message(data, msg_class)
            except (ImportError, LookupError):
                if self.mode == 'ros':
                    raise
        if self._dynamic is None:
            from mcap_ros2.decoder import DecoderFactory
            self._dynamic = DecoderFactory()
        decoder = self._dynamic.decoder_for('cdr', schema)
        if decoder is None:
            raise ValueError('cannot decode %s (schema encoding %r)'
                             % (schema.name, schema.encoding))
        return decoder


def read_messages(path, topics=None, decode='auto', time_order=True):
    """Yield ``(topic, type_name, log_time_ns, message)`` of a recording in log time order.

    :param topics: topic names to read (None = all).
    :param time_order: False = in file order (no merge by log time: about 25 % faster on
        long recordings; for readers that key the messages by stamp themselves).
    :param decode: ``'ros'`` = rclpy message objects (``rclpy.serialization``),
        ``'dynamic'`` = mcap_ros2 objects built from the stored schema (no ROS needed),
        ``'auto'`` = ros where the type is importable, else dynamic.
    """
    decoders = MessageDecoders(decode)
    for log_ns, _publish_ns, topic, schema, data in iter_records(path, topics, time_order):
        yield topic, schema.name if schema else '', log_ns, decoders(schema, data)


def recording_info(path):
    """Return ``{'start_ns', 'end_ns', 'message_count', 'topics': {topic: (type, count)}}``."""
    from mcap.reader import make_reader
    info = {'start_ns': None, 'end_ns': None, 'message_count': 0, 'topics': {}}
    for file_path in mcap_files(path):
        if not _complete(file_path):    # cut off: count what can be read
            for schema, channel, message in _scan_cut_off(file_path, None):
                start, end = info['start_ns'], info['end_ns']
                info['start_ns'] = message.log_time if start is None else min(
                    start, message.log_time)
                info['end_ns'] = message.log_time if end is None else max(end, message.log_time)
                info['message_count'] += 1
                old_type, old_count = info['topics'].get(channel.topic, (None, 0))
                schema_name = schema.name if schema is not None else old_type
                info['topics'][channel.topic] = (schema_name, old_count + 1)
            continue
        with open(file_path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        if summary is None or summary.statistics is None:
            raise ValueError('%s has no MCAP summary (recording not closed?)' % file_path)
        stats = summary.statistics
        if stats.message_count:
            start, end = stats.message_start_time, stats.message_end_time
            info['start_ns'] = start if info['start_ns'] is None else min(info['start_ns'], start)
            info['end_ns'] = end if info['end_ns'] is None else max(info['end_ns'], end)
        info['message_count'] += stats.message_count
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            old_type, old_count = info['topics'].get(channel.topic, (None, 0))
            count = stats.channel_message_counts.get(channel_id, 0)
            info['topics'][channel.topic] = (schema.name if schema else old_type,
                                             old_count + count)
    return info
