"""Tests of crane_bringup.plotting: field specs, PNG figures from recordings."""

import io
import math

from builtin_interfaces.msg import Time
from crane_bringup import plotting
from crane_bringup.recording import RecordingWriter, serialize_message_exact
from crane_msgs.msg import WinchFeedback
import matplotlib.image
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

JOINTS = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
PERIOD_NS = 20_000_000


def make_recording(path, count=50):
    """Write estimate / truth joint states and winch feedback (sines) to ``path``."""
    with RecordingWriter(path) as writer:
        for topic in ('/crane/joint_states', '/crane/sim/joint_states'):
            writer.add_topic(topic, 'sensor_msgs/msg/JointState')
        writer.add_topic('/crane/io/winch', 'crane_msgs/msg/WinchFeedback')
        for k in range(count):
            t_ns = 10_000_000_000 + k * PERIOD_NS
            header = Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9))
            angle = 0.7 + 0.2 * math.sin(0.2 * k)
            for offset, topic in enumerate(('/crane/joint_states', '/crane/sim/joint_states')):
                msg = JointState(header=header, name=JOINTS,
                                 position=[0.0, angle + 0.01 * offset, -angle])
                writer.write(topic, serialize_message_exact(msg), t_ns + offset)
            writer.write('/crane/io/winch', serialize_message_exact(WinchFeedback(
                header=header, wire_on_reel=2.0 - 0.01 * k)), t_ns + 2)
    return path


@pytest.fixture
def recording(tmp_path):
    """Return the path of a small recording, a rosbag2 folder."""
    return make_recording(str(tmp_path / 'run1'))


def read_png(path):
    """Return the RGBA pixels of a PNG; check it is a real, non-blank image."""
    pixels = matplotlib.image.imread(path)
    assert pixels.ndim == 3 and pixels.shape[2] in (3, 4)
    assert np.ptp(pixels[..., :3]) > 0.5   # lines and text, not a blank canvas
    return pixels


def expected_shape(panels):
    """Return the PNG (rows, columns) for ``panels`` stacked subplots at the defaults."""
    return (round((plotting.PANEL_HEIGHT_IN * panels + 0.6) * plotting.DPI),
            round(plotting.FIGURE_WIDTH_IN * plotting.DPI))


def test_plot_recording_one_axis_per_spec(recording, tmp_path):
    output = str(tmp_path / 'fig' / 'joints.png')
    axes = plotting.plot_recording(recording, [
        '/crane/joint_states:position[1]+sim/joint_states:position[lower_arm_joint]',
        'io/winch:wire_on_reel',
        '/crane/sim/joint_states:position[2]'], output)
    assert axes == 3
    assert read_png(output).shape[:2] == expected_shape(3)


def test_overlay_puts_everything_on_one_axis(recording, tmp_path):
    output = str(tmp_path / 'overlay.png')
    axes = plotting.plot_recording(recording, ['crane/joint_states:position[1]',
                                               'io/winch:wire_on_reel'], output, overlay=True)
    assert axes == 1
    assert read_png(output).shape[:2] == expected_shape(1)


def test_plot_series_for_reports(tmp_path):
    t = np.linspace(0.0, 2.0, 101)
    output = str(tmp_path / 'report.png')
    axes = plotting.plot_series([('reference', t, np.sin(t)), ('measured', t, np.cos(t))],
                                output, title='Step', ylabel='theta2 [rad]')
    assert axes == 1
    assert read_png(output).shape[:2] == expected_shape(1)
    with pytest.raises(ValueError, match="'bad': t has 3 samples but y has 2"):
        plotting.plot_series([('bad', [0, 1, 2], [0, 1])], str(tmp_path / 'bad.png'))
    with pytest.raises(ValueError, match='no panels'):
        plotting.plot_panels([], str(tmp_path / 'none.png'))


def test_cli_writes_png_and_lists_fields(recording, tmp_path, capsys):
    output = str(tmp_path / 'cli.png')
    assert plotting.main([recording, 'sim/joint_states:position[1]', '-o', output,
                          '--stamp']) == 0
    assert read_png(output).shape[:2] == expected_shape(1)
    assert plotting.main([recording, '--list']) == 0
    listing = capsys.readouterr().out
    assert '/crane/io/winch [crane_msgs/msg/WinchFeedback] 50 messages' in listing
    assert '/crane/io/winch:wire_on_reel' in listing
    assert '/crane/sim/joint_states:position[1]' in listing
    assert plotting.main([recording, 'joint_states:position[1]', '-o', output]) == 2
    assert 'ambiguous' in capsys.readouterr().err
    assert plotting.main([recording, 'io/winch:wire_on_reeel', '-o', output]) == 2
    assert "field 'wire_on_reeel'" in capsys.readouterr().err
    # an index no message has plots nothing: an error, not an empty figure
    assert plotting.main([recording, 'sim/joint_states:position[9]', '-o', output]) == 2
    assert 'no value in any of its 50 messages' in capsys.readouterr().err


def test_plotted_data_are_the_recorded_values(recording):
    """The series behind a spec are the recorded numbers (time from the recording start)."""
    from crane_bringup.recording import multi_series
    specs = plotting.parse_spec('/crane/sim/joint_states:position[1]+io/winch:wire_on_reel')
    recorded = {'/crane/joint_states', '/crane/sim/joint_states', '/crane/io/winch'}
    resolved = [(plotting.resolve_topic(topic, recorded), field) for topic, field in specs]
    (t_angle, angle), (t_wire, wire) = multi_series(recording, resolved)
    k = np.arange(50)
    np.testing.assert_allclose(angle, 0.71 + 0.2 * np.sin(0.2 * k))
    np.testing.assert_allclose(t_angle, k * 0.02 + 1e-9, atol=1e-12)
    np.testing.assert_allclose(wire, 2.0 - 0.01 * k)
    np.testing.assert_allclose(t_wire, k * 0.02 + 2e-9, atol=1e-12)


@pytest.mark.parametrize('text', ['position[1]', '/a:', ':x', '/a:x+/b'])
def test_bad_specs_are_rejected(text):
    with pytest.raises(ValueError, match='bad plot spec'):
        plotting.parse_spec(text)


def test_axis_label():
    assert plotting.axis_label(['position[1]', 'position[lower_arm_joint]']) == 'position'
    assert plotting.axis_label(['position[1]']) == 'position[1]'
    assert plotting.axis_label(['wire_on_reel', 'position[1]']) == 'position[1], wire_on_reel'


def test_topic_resolution():
    recorded = {'/crane/joint_states', '/crane/sim/joint_states'}
    assert plotting.resolve_topic('sim/joint_states', recorded) == '/crane/sim/joint_states'
    assert plotting.resolve_topic('/crane/joint_states', recorded) == '/crane/joint_states'
    with pytest.raises(ValueError, match='ambiguous'):
        plotting.resolve_topic('joint_states', recorded)
    with pytest.raises(ValueError, match='not in the recording'):
        plotting.resolve_topic('imu', recorded)


def test_numeric_fields_of_a_message():
    fields = plotting.numeric_fields(JointState(name=JOINTS, position=[1.0, 2.0, 3.0]))
    assert fields[:2] == ['header.stamp', 'position[0]']
    assert 'position[2]' in fields and 'name[0]' not in fields


def test_list_fields_writes_to_a_stream(recording):
    out = io.StringIO()
    plotting.list_fields(recording, out=out)
    assert out.getvalue().count(' messages') == 3
