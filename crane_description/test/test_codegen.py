"""The committed _generated_dynamics.py is what the generator produces (byte for byte)."""

import os

import pytest

sympy = pytest.importorskip('sympy')

from crane_description.codegen import derivation, generate_dynamics, separated  # noqa: E402


def test_generated_module_is_reproducible(tmp_path):
    """Regenerate (about 2 s) and compare with the committed file."""
    committed = generate_dynamics.default_output_path()
    assert os.path.isfile(committed)
    out = tmp_path / '_generated_dynamics.py'
    assert generate_dynamics.main([str(out)]) == 0
    with open(committed) as stream:
        expected = stream.read()
    assert out.read_text() == expected, (
        'regenerate: python -m crane_description.codegen.generate_dynamics')


def test_generated_module_lists_parameters():
    from crane_description import _generated_dynamics
    assert _generated_dynamics.PARAMETER_NAMES == tuple(derivation.PARAMETER_NAMES)
    assert set(_generated_dynamics.INERTIA_NAMES) >= {'d11', 'd22', 'd23', 'd33'}


def test_separated_form_is_checked_against_the_direct_derivation():
    """check_separated passes for the derivation and fails for a wrong direct term."""
    derived = derivation.derive()
    names = ['d11', 'd11_2', 'd23_3', 'ds0z_2']
    for variant in ('exact', 'welded'):
        separated.check_separated(derived, variant, names)
    wrong = dict(derived)
    wrong['exact'] = dict(derived['exact'], d23_3=derived['exact']['d23_3'] * 1.001)
    with pytest.raises(AssertionError, match='d23_3'):
        separated.check_separated(wrong, 'exact', names)
