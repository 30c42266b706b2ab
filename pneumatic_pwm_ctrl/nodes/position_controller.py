"""Placeholder for the position_controller executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that position_controller is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='position_controller',
        description='position_controller (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('position_controller: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
