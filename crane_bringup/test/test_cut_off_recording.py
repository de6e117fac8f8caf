"""A recording cut off mid-record is read up to its last whole message (issue 24, item 5).

A ``crane record`` killed while writing, a full disk or an interrupted copy leave an MCAP
file without its summary and footer, ending inside a record: ``crane plot`` printed a
traceback from the mcap reader.  The readers now scan such a file from its start up to
the last whole message (also the messages of the chunk the cut went through) and print
one warning naming what was lost; only a file cut inside its header is an error.

Each file here is a complete recording cut at seeded random byte offsets; what is read
must be exactly the start of what the complete file holds, and at least every message of
the chunks that end before the cut (with uncompressed chunks: every message whose record
ends before the cut).
"""

import io
import os
import random
import subprocess
import sys

from crane_bringup.recording import (read_raw, recording_info, RecordingError,
                                     RecordingWriter, serialize_message_exact)
from crane_msgs.msg import AdcFrame, DigitalInputs, WinchFeedback
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from builtin_interfaces.msg import Time

START_NS = 1_700_000_000_000_000_000
COUNT = 400


def _stamp(ns):
    return Time(sec=ns // 1000000000, nanosec=ns % 1000000000)


def write_recording(path, compression='zstd', count=COUNT):
    """Write ``count`` periods of io/adc, io/digital, io/winch, sim/joint_states (many chunks)."""
    with RecordingWriter(path, compression=compression, chunk_size=4096) as writer:
        writer.add_topic('/crane/io/adc', 'crane_msgs/msg/AdcFrame')
        writer.add_topic('/crane/io/digital', 'crane_msgs/msg/DigitalInputs')
        writer.add_topic('/crane/io/winch', 'crane_msgs/msg/WinchFeedback')
        writer.add_topic('/crane/sim/joint_states', 'sensor_msgs/msg/JointState')
        for k in range(count):
            ns = START_NS + k * 10_000_000
            header = Header(stamp=_stamp(ns), frame_id='plc')
            messages = (
                ('/crane/io/adc', AdcFrame(header=header, channels=['a', 'b'],
                                           counts=[k, -k])),
                ('/crane/io/digital', DigitalInputs(header=header)),
                ('/crane/io/winch', WinchFeedback(header=header, wire_on_reel=3.0 - 1e-3 * k)),
                ('/crane/sim/joint_states', JointState(
                    header=header, name=['base_joint', 'lower_arm_joint'],
                    position=[0.001 * k, 0.5 + 0.001 * k])))
            for offset, (topic, msg) in enumerate(messages):
                writer.write(topic, serialize_message_exact(msg), ns + 1000 + offset, ns)
    return path


def _message_ends(path):
    """Return, for the complete file ``path``, [(end of the message's chunk, end of its record)].

    Both are byte offsets in the file, in file order of the messages; the record end is
    only known for uncompressed chunks (else None).  Taken from the summary's chunk
    indexes and the message index records, independent of the reader under test.
    """
    from mcap.data_stream import ReadDataStream
    from mcap.reader import make_reader
    from mcap.records import Chunk, MessageIndex
    with open(path, 'rb') as stream:
        data = stream.read()
        summary = make_reader(io.BytesIO(data)).get_summary()
    ends = []
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        chunk_end = index.chunk_start_offset + index.chunk_length
        chunk = Chunk.read(ReadDataStream(io.BytesIO(data[index.chunk_start_offset + 9:])))
        records_start = (index.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4
                         + len(chunk.compression) + 8)
        offsets = []
        for channel_offset in index.message_index_offsets.values():
            stream = ReadDataStream(io.BytesIO(data[channel_offset + 9:]))
            offsets += [offset for _, offset in MessageIndex.read(stream).records]
        for offset in sorted(offsets):
            if chunk.compression:
                ends.append((chunk_end, None))
            else:
                length = int.from_bytes(chunk.data[offset + 1:offset + 9], 'little')
                ends.append((chunk_end, records_start + offset + 9 + length))
    return ends


@pytest.fixture(scope='module', params=['zstd', 'none'])
def complete(request, tmp_path_factory):
    """Return a complete recording (zstd or uncompressed chunks) and what it holds."""
    path = str(tmp_path_factory.mktemp('cut') / ('full_%s.mcap' % request.param))
    write_recording(path, compression=request.param)
    with open(path, 'rb') as stream:
        data = stream.read()
    return dict(path=path, data=data, compression=request.param,
                messages=list(read_raw(path, time_order=False)), ends=_message_ends(path))


def _cut(complete, tmp_path, offset):
    path = str(tmp_path / ('cut_%d.mcap' % offset))
    with open(path, 'wb') as stream:
        stream.write(complete['data'][:offset])
    return path


def test_a_cut_off_recording_is_read_up_to_its_last_whole_message(complete, tmp_path, capfd):
    assert len(complete['messages']) == 4 * COUNT
    assert len(complete['ends']) == 4 * COUNT
    size = len(complete['data'])
    rng = random.Random(24)
    offsets = sorted(rng.randrange(200, size - 1) for _ in range(12)) + [size - 1]
    for offset in offsets:
        path = _cut(complete, tmp_path, offset)
        got = list(read_raw(path, time_order=False))
        warning = capfd.readouterr().err
        assert got == complete['messages'][:len(got)], 'not the start of the recording'
        whole_chunks = sum(1 for chunk_end, _ in complete['ends'] if chunk_end <= offset)
        assert len(got) >= whole_chunks, (offset, len(got), whole_chunks)
        if complete['compression'] == 'none':
            whole = sum(1 for _, end in complete['ends'] if end <= offset)
            assert len(got) == whole, (offset, len(got), whole)
        assert warning.count('\n') == 1, warning
        assert 'is cut off' in warning and path in warning, warning
        assert 'read %d whole message(s)' % len(got) in warning, warning
        # in log time order too, and recording_info counts the same
        in_time = list(read_raw(path))
        assert sorted(in_time, key=lambda m: m.log_time_ns) == in_time
        assert sorted(in_time) == sorted(got)
        info = recording_info(path)
        assert info['message_count'] == len(got)
        if got:
            assert info['end_ns'] == max(m.log_time_ns for m in got)


def test_a_recording_cut_off_in_its_header_is_an_error(complete, tmp_path):
    for offset in (0, 4, 9, 30):
        path = _cut(complete, tmp_path, offset)
        with pytest.raises(RecordingError, match='cut off inside its MCAP header'):
            list(read_raw(path))


def _crane(*arguments, env=None):
    return subprocess.run([sys.executable, '-m', 'crane_bringup.cli'] + list(arguments),
                          capture_output=True, text=True, timeout=120, env=env)


def test_crane_plot_of_a_cut_off_recording_plots_what_is_there(complete, tmp_path):
    offset = random.Random(5).randrange(len(complete['data']) // 3, len(complete['data']))
    path = _cut(complete, tmp_path, offset)
    output = str(tmp_path / 'plot.png')
    result = _crane('plot', path, '/crane/sim/joint_states:position[1]', '-o', output)
    assert result.returncode == 0, result.stderr
    assert os.path.getsize(output) > 0
    assert 'Traceback' not in result.stderr
    assert 'is cut off' in result.stderr, result.stderr


def test_crane_plot_of_a_file_cut_in_its_header_is_one_line(complete, tmp_path):
    path = _cut(complete, tmp_path, 20)
    result = _crane('plot', path, '/crane/sim/joint_states:position[1]', '-o',
                    str(tmp_path / 'plot.png'))
    assert result.returncode != 0
    assert 'Traceback' not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'crane plot' in lines[0] and 'header' in lines[0], lines


@pytest.mark.ros
def test_crane_replay_of_a_cut_off_recording_replays_what_is_there(complete, tmp_path):
    from crane_bringup.domains import DomainLease, ros_environment
    offset = random.Random(7).randrange(len(complete['data']) // 3, len(complete['data']))
    path = _cut(complete, tmp_path, offset)
    lease = DomainLease()
    try:
        result = _crane('replay', path, '--rate', '20', env=ros_environment(lease.domain_id))
    finally:
        lease.release()
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Traceback' not in result.stderr
    assert 'is cut off' in result.stderr, result.stderr
    expected = sum(1 for m in read_raw(path) if m.topic.startswith('/crane/io/'))
    counts = [line.split() for line in result.stdout.splitlines()
              if line.startswith('[crane replay]') and '/crane/io/' in line
              and line.split()[2].isdigit()]
    assert sum(int(fields[2]) for fields in counts) == expected, result.stdout


def test_crane_replay_of_a_file_cut_in_its_header_is_one_line(complete, tmp_path):
    path = _cut(complete, tmp_path, 12)
    result = _crane('replay', path)
    assert result.returncode != 0
    assert 'Traceback' not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'crane replay' in lines[0] and 'header' in lines[0], lines
