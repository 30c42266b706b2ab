"""Placeholder for the force_controller executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that force_controller is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='force_controller',
        description='force_controller (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('force_controller: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
