"""Placeholder for the pneumatic_reproduce executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that pneumatic_reproduce is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='pneumatic_reproduce',
        description='pneumatic_reproduce (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('pneumatic_reproduce: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
