"""Placeholder for the plant_sim executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that plant_sim is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='plant_sim',
        description='plant_sim (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('plant_sim: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
