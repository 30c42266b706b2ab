"""Placeholder for the bag_recorder executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that bag_recorder is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='bag_recorder',
        description='bag_recorder (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('bag_recorder: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
