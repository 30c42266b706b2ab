#!/usr/bin/env python3
"""
Render the numbers README.md, docs/EXPERIMENTS.md and docs/MODEL.md quote from the facts.

    python scripts/gen_doc_facts.py           # rewrite the <!-- facts: ... --> blocks
    python scripts/gen_doc_facts.py --check   # exit 1 if a block is out of date

The paper's tables come from pneumatic_pwm_ctrl/analysis/paper.py, what the package
measured from docs/reproduction.json (regenerate it with pneumatic_reproduce first),
the default rig's figures from the core's parameters and model.
"""

import argparse
from pathlib import Path
import sys

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pneumatic_pwm_ctrl.analysis.docfacts import load_facts, render_blocks  # noqa: E402

DOCS = ('README.md', 'docs/EXPERIMENTS.md', 'docs/MODEL.md')


def main(argv=None):
    """Write or check the facts blocks."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--check', action='store_true', help='exit 1 if a block is stale')
    args = ap.parse_args(argv)
    facts = load_facts(REPO / 'docs' / 'reproduction.json')
    stale = []
    for name in DOCS:
        path = REPO / name
        text = path.read_text(encoding='utf-8')
        new = render_blocks(text, facts)
        if new != text:
            stale.append(name)
            if not args.check:
                path.write_text(new, encoding='utf-8')
                print(f'wrote {path}')
    if args.check and stale:
        print(f'out of date: {", ".join(stale)}: run python scripts/gen_doc_facts.py',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
