"""Placeholder for the operator_sim executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that operator_sim is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='operator_sim',
        description='operator_sim (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('operator_sim: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
