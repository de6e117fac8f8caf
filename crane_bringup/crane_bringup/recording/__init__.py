"""Record ROS 2 topics into MCAP files that rosbag2, PlotJuggler and Foxglove read.

There is no rosbag2 / ``ros2 bag`` in the PyPI build of ROS 2 Jazzy, so the lab records
with the ``mcap`` library directly, following rosbag2's MCAP conventions
(rosbag2_storage_mcap, docs/message_definition_encoding.md of ros2/rosbag2):

* profile ``ros2``; one schema per message type, named ``pkg/msg/Type``, encoding
  ``ros2msg``, data = the *complete* message definition: the type's ``.msg`` text, then for
  every nested type (depth first, each once) a line of 80 ``=``, a line
  ``MSG: pkg/Type`` and that type's ``.msg`` text, exactly as rosbag2's
  ``LocalMessageDefinitionSource`` builds it from ``share/<pkg>/msg/<Type>.msg``;
* one channel per topic, message encoding ``cdr``, channel metadata
  ``offered_qos_profiles`` (YAML, rosbag2 format version 9) and ``topic_type_hash``;
* messages are the raw CDR bytes of a ``raw=True`` subscription (no deserialization on
  the recording path); ``log_time`` = receive time on the node clock (ROS time: sim time
  from ``/clock`` when ``use_sim_time`` is set), ``publish_time`` = the message's
  ``header.stamp`` when the type starts with a ``std_msgs/Header``, else the receive time.

Output layout (chosen by the path):

* ``name.mcap``: one MCAP file;
* anything else: a rosbag2 folder ``name/`` holding ``name_0.mcap`` and a rosbag2
  ``metadata.yaml`` (version 9, storage ``mcap``), the layout of ``ros2 bag record -s mcap``
  (meant for ``ros2 bag info/play`` on a ROS install; checked here with rosbags, which
  also verifies the stored type hashes against the definitions).

Reading: :func:`read_messages` (deserialized messages), :func:`read_raw` (bytes, for
replay), :func:`series` / :func:`multi_series` (numeric time series of a field,
e.g. ``series(path, '/crane/sim/joint_states', 'position[1]')``).  They accept a file or a
folder.  Only :class:`Recorder` needs rclpy; the writer and the readers work without it
(the readers then decode with mcap_ros2's schema-driven decoder).

Modules: :mod:`.definitions` (message definitions, type hashes, QoS in rosbag2's form),
:mod:`.writer` (:class:`RecordingWriter`), :mod:`.recorder` (:class:`Recorder`, rclpy),
:mod:`.reader` (the readers, cut-off files), :mod:`.series` (field paths, time series),
:mod:`.cli` (``crane record``, ``python -m crane_bringup.recording``).  Every public name
is importable from this package.
"""

from crane_bringup.recording.cli import add_arguments, default_output_path, main, run
from crane_bringup.recording.definitions import (
    canonical_type_name, DEFINITION_SEPARATOR, header_first, header_stamp_ns,
    import_message_type, message_definition, PRIMITIVE_TYPES, qos_to_dict,
    serialize_message_exact, split_type_name, type_description_hash)
from crane_bringup.recording.reader import (
    mcap_files, RawMessage, read_messages, read_raw, recording_info, RecordingError)
from crane_bringup.recording.recorder import DEFAULT_EXCLUDE, Recorder, RECORDER_QUEUE_DEPTH
from crane_bringup.recording.series import (
    FieldError, multi_series, NAME_FIELDS, parse_field_path, resolve_field, series)
from crane_bringup.recording.writer import RecordingWriter

__all__ = [
    'add_arguments', 'canonical_type_name', 'default_output_path', 'DEFAULT_EXCLUDE',
    'DEFINITION_SEPARATOR', 'FieldError', 'header_first', 'header_stamp_ns',
    'import_message_type', 'main', 'mcap_files', 'message_definition', 'multi_series',
    'NAME_FIELDS', 'parse_field_path', 'PRIMITIVE_TYPES', 'qos_to_dict', 'RawMessage',
    'read_messages', 'read_raw', 'Recorder', 'RECORDER_QUEUE_DEPTH', 'recording_info',
    'RecordingError', 'RecordingWriter', 'resolve_field', 'run', 'serialize_message_exact',
    'series', 'split_type_name', 'type_description_hash',
]
