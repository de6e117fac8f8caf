"""Argument types of the ``crane`` command line: a bad number is a usage error.

With these types argparse rejects e.g. ``crane sweep --masses -3`` up front with the
option's name and exit code 2, as it does an unknown scenario name, instead of a
ValueError from the in-process lab.
"""

import argparse
import math


def _bounded(convert, minimum, strict, doc):
    """Return an argparse type: ``convert(text)``, finite, >= (``strict``: >) ``minimum``."""
    relation = '>' if strict else '>='

    def check(text):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError('not a number: %r' % text) from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError('must be finite, got %r' % text)
        if value < minimum or (strict and value == minimum):
            message = 'must be %s %s, got %r' % (relation, minimum, text)
            raise argparse.ArgumentTypeError(message)
        return value

    check.__doc__ = doc
    return check


non_negative_float = _bounded(float, 0, False, 'A finite float >= 0 (a load [kg], a wait [s]).')
positive_float = _bounded(float, 0, True, 'A finite float > 0 (a duration [s], a rate).')
non_negative_int = _bounded(int, 0, False, 'An int >= 0 (a seed; a job count, 0 = automatic).')
positive_int = _bounded(int, 1, False, 'An int >= 1 (a process count).')


def _from_check(check, doc):
    """Return an argparse type from ``check(text) -> value`` raising ValueError."""
    def convert(text):
        try:
            return check(text)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    convert.__doc__ = doc
    return convert


def _load_mass(text):
    from crane_bringup.graph import check_load_mass
    return check_load_mass(text)


def _namespace(text):
    from crane_bringup.graph import check_namespace
    return check_namespace(text)


load_mass = _from_check(_load_mass, 'A load on the wire [kg] in [0, 200] (the nodes\' range).')
namespace = _from_check(_namespace, 'A ROS namespace (crane_a -> /crane_a).')


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line: the command, the cause, the fix.

    argparse prints the whole usage before its error; here the line names the command
    (``crane up: error: argument --load: ...``) and points at its ``--help``.  Exit code 2
    as argparse's.  Sub-parsers (``add_subparsers``) are of the same class.
    """

    def error(self, message):
        """Print ``<prog>: error: <message>; see <prog> --help`` on stderr, exit 2."""
        self.exit(2, '%s: error: %s; see %s --help\n' % (
            self.prog, ' '.join(str(message).split()), self.prog))
