"""Placeholder for the reference_generator executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that reference_generator is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='reference_generator',
        description='reference_generator (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('reference_generator: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
