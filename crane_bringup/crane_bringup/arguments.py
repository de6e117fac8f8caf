"""Argument types of the ``crane`` command line: a bad number is a usage error.

``crane sweep --masses -3`` used to end in a ValueError traceback from the in-process
lab; with these types argparse rejects it up front with the option's name and exit
code 2, as it does an unknown scenario name.
"""

import argparse
import math


def _number(text, convert):
    try:
        value = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError('not a number: %r' % text) from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError('must be finite, got %r' % text)
    return value


def non_negative_float(text):
    """Return ``text`` as a finite float >= 0 (a load mass [kg], a wait [s])."""
    value = _number(text, float)
    if value < 0.0:
        raise argparse.ArgumentTypeError('must be >= 0, got %r' % text)
    return value


def positive_float(text):
    """Return ``text`` as a finite float > 0 (a duration [s], a rate factor)."""
    value = _number(text, float)
    if value <= 0.0:
        raise argparse.ArgumentTypeError('must be > 0, got %r' % text)
    return value


def non_negative_int(text):
    """Return ``text`` as an int >= 0 (a seed, a job count where 0 = automatic)."""
    value = _number(text, int)
    if value < 0:
        raise argparse.ArgumentTypeError('must be >= 0, got %r' % text)
    return value


def positive_int(text):
    """Return ``text`` as an int >= 1 (a process count)."""
    value = _number(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError('must be >= 1, got %r' % text)
    return value
