"""Placeholder for the teleop_coordinator executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that teleop_coordinator is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='teleop_coordinator',
        description='teleop_coordinator (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('teleop_coordinator: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
