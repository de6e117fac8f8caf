"""Print the table of every bench figure (JSON lines from ``--json``) with target and mark.

Usage: python bench/summary.py FIGURES.jsonl [--markdown]
``--markdown`` prints the table as Markdown with the date, the machine and the host load
(the form of bench/README.md).
"""

import argparse
import datetime
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import format_value, load_average, machine, verdict  # noqa: E402


def read(path):
    """Return the figure dicts of a JSON-lines file."""
    with open(path) as stream:
        return [json.loads(line) for line in stream if line.strip()]


def target_text(entry):
    """Return '<= 8' etc., or '-' without a target."""
    if entry['op'] is None:
        return '-'
    return '%s %s' % (entry['op'], format_value(entry['target']))


def main(argv=None):
    """Print the table; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('figures')
    parser.add_argument('--markdown', action='store_true')
    args = parser.parse_args(argv)
    entries = read(args.figures)
    with_target = [e for e in entries if e['op'] is not None]
    met = sum(1 for e in with_target if verdict(e) == 'pass')
    if args.markdown:
        print('Run of %s on %s; load average at the end %s.' % (
            datetime.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z'), machine(),
            load_average()))
        print()
        print('| figure | value | target | mark |')
        print('|---|---|---|---|')
        for e in entries:
            print('| %s | %s %s | %s | %s |' % (
                e['label'], format_value(e['value']), e['unit'], target_text(e),
                verdict(e) or '-'))
        print()
        print('Details:')
        print()
        for e in entries:
            if e['detail']:
                print('* %s: %s' % (e['label'], e['detail']))
    else:
        width = max(len(e['label']) for e in entries)
        print('=' * (width + 40))
        print('%-*s  %12s  %-12s %s' % (width, 'figure', 'value', 'target', 'mark'))
        print('-' * (width + 40))
        for e in entries:
            print('%-*s  %12s  %-12s %s' % (
                width, e['label'], format_value(e['value']) + ' ' + e['unit'],
                target_text(e), verdict(e) or '-'))
        print('-' * (width + 40))
        print('%d of %d targets met; %s; load average %s' % (
            met, len(with_target), machine(), load_average()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
