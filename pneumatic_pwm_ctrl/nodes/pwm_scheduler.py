"""Placeholder for the pwm_scheduler executable; its developer will replace this module."""

import argparse
import sys


def main(argv=None):
    """Parse the command line, then report that pwm_scheduler is not implemented yet."""
    parser = argparse.ArgumentParser(
        prog='pwm_scheduler',
        description='pwm_scheduler (placeholder: not implemented yet).')
    parser.parse_known_args(argv)
    print('pwm_scheduler: not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
