"""The MCAP writer of a recording: one file or a rosbag2 folder, ROS-free."""

import os

import yaml

from crane_bringup.recording.definitions import (canonical_type_name, message_definition,
                                                 type_description_hash)


class RecordingWriter:
    """Write raw CDR messages into an MCAP file (or rosbag2 folder) the rosbag2 way.

    ROS-free (needs only ``mcap`` and the ``.msg`` files in the ament index).

    :param path: ``*.mcap`` for one file, else a rosbag2 folder (must not exist).
    :param compression: MCAP chunk compression, ``'zstd'``, ``'lz4'`` or ``'none'``.
    """

    def __init__(self, path, compression='zstd', chunk_size=1024 * 1024):
        from mcap.writer import CompressionType, Writer
        path = os.fspath(path)
        if not path:
            raise ValueError('recording path is empty')
        if os.path.exists(path):
            raise ValueError('recording %s exists already; not overwriting' % path)
        try:
            compression_type = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                                'none': CompressionType.NONE}[compression]
        except KeyError:
            raise ValueError('compression must be zstd, lz4 or none, not %r'
                             % (compression,)) from None
        self.path = path
        if path.endswith('.mcap'):
            self.folder = None
            self.mcap_path = path
            parent = os.path.dirname(os.path.abspath(path))
            os.makedirs(parent, exist_ok=True)
        else:
            self.folder = path
            os.makedirs(path)
            name = os.path.basename(os.path.normpath(path))
            self.mcap_path = os.path.join(path, name + '_0.mcap')
        self._stream = open(self.mcap_path, 'wb')
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=compression_type)
        self._writer.start(profile='ros2', library='crane_bringup.recording (mcap %s)'
                           % _mcap_version())
        self._schemas = {}
        self._topics = {}   # topic -> dict(channel, type, hash, qos, count)
        self.message_count = 0
        self.start_ns = None
        self.end_ns = None
        self.closed = False

    def add_topic(self, topic, type_name, offered_qos_profiles=(), definition=None):
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``); return its channel id.

        :param offered_qos_profiles: rosbag2 QoS dicts (:func:`qos_to_dict`) of the
            publishers, stored as channel metadata (``ros2 bag play`` reuses them).
        :param definition: complete ros2msg text; default :func:`message_definition`.
        """
        if topic in self._topics:
            entry = self._topics[topic]
            if entry['type'] != canonical_type_name(type_name):
                raise ValueError('topic %s is recorded as %s, cannot add it as %s'
                                 % (topic, entry['type'], type_name))
            return entry['channel']
        type_name = canonical_type_name(type_name)
        type_hash = type_description_hash(type_name)
        if type_name not in self._schemas:
            text = definition if definition is not None else message_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8'))
        qos = [dict(q) for q in offered_qos_profiles]
        metadata = {'offered_qos_profiles': yaml.safe_dump(qos, sort_keys=False)
                    if qos else ''}
        if type_hash:
            metadata['topic_type_hash'] = type_hash
        channel = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata=metadata)
        self._topics[topic] = {'channel': channel, 'type': type_name, 'hash': type_hash,
                               'qos': qos, 'count': 0}
        return channel

    @property
    def topics(self):
        """Return ``{topic: (type_name, message_count)}`` of what was registered."""
        return {topic: (entry['type'], entry['count']) for topic, entry in self._topics.items()}

    def write(self, topic, data, log_time_ns, publish_time_ns=None):
        """Append one message (CDR bytes) of a registered topic."""
        if self.closed:
            raise ValueError('recording %s is closed' % self.path)
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError('topic %s was not added to the recording' % topic)
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise ValueError('log time of a message on %s is negative (%d ns)'
                             % (topic, log_time_ns))
        publish_time_ns = log_time_ns if publish_time_ns is None else max(0, int(publish_time_ns))
        entry['count'] += 1
        self._writer.add_message(channel_id=entry['channel'], log_time=log_time_ns,
                                 data=bytes(data), publish_time=publish_time_ns,
                                 sequence=entry['count'])
        self.message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

    def bagfile_information(self):
        """Return the rosbag2 ``rosbag2_bagfile_information`` dict (metadata version 9)."""
        start = self.start_ns or 0
        duration = (self.end_ns - self.start_ns) if self.message_count else 0
        name = os.path.basename(self.mcap_path)
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self.message_count,
            'topics_with_message_count': [{
                'topic_metadata': {
                    'name': topic,
                    'type': entry['type'],
                    'serialization_format': 'cdr',
                    'offered_qos_profiles': entry['qos'],
                    'type_description_hash': entry['hash'],
                },
                'message_count': entry['count'],
            } for topic, entry in self._topics.items()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': self.message_count}],
            'custom_data': {},
            'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
        }

    def close(self):
        """Finish the MCAP file (summary, index) and write metadata.yaml for a folder."""
        if self.closed:
            return
        self.closed = True
        info = self.bagfile_information()
        self._writer.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(info, sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        if self.folder is not None:
            tmp = os.path.join(self.folder, 'metadata.yaml.tmp')
            with open(tmp, 'w', encoding='utf-8') as stream:
                yaml.safe_dump({'rosbag2_bagfile_information': info}, stream, sort_keys=False)
            os.replace(tmp, os.path.join(self.folder, 'metadata.yaml'))

    def __enter__(self):
        """Use as a context manager (closes on exit)."""
        return self

    def __exit__(self, *exc):
        """Close the recording."""
        self.close()


def _mcap_version():
    try:
        from importlib.metadata import version
        return version('mcap')
    except Exception:
        return '?'
