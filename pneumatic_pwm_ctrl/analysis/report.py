"""Placeholder for the pneumatic_bag_report executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that pneumatic_bag_report is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='pneumatic_bag_report',
        description='pneumatic_bag_report (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('pneumatic_bag_report: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
