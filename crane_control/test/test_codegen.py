"""The committed _generated_backstepping.py is what the generator prints (byte for byte)."""

import os

from crane_control.codegen import generate_backstepping


def test_generated_module_is_reproducible(tmp_path):
    committed = generate_backstepping.default_output_path()
    assert os.path.isfile(committed)
    out = tmp_path / '_generated_backstepping.py'
    assert generate_backstepping.main([str(out)]) == 0
    with open(committed) as stream:
        expected = stream.read()
    assert out.read_text() == expected, (
        'regenerate: python -m crane_control.codegen.generate_backstepping')


def test_structural_zeros_and_ones_are_left_out():
    zero, one = generate_backstepping.ZERO, generate_backstepping.ONE
    assert generate_backstepping.mul('a', zero) is zero
    assert generate_backstepping.mul(one, 'a', 'b') == 'a * b'
    assert generate_backstepping.add(zero, 'a', zero, 'b') == 'a + b'
    assert generate_backstepping.sub(zero, 'a * b') == '-(a * b)'
    assert generate_backstepping.sub('a', zero) == 'a'
