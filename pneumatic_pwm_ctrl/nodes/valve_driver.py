"""Placeholder for the valve_driver executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that valve_driver is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='valve_driver',
        description='valve_driver (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('valve_driver: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
