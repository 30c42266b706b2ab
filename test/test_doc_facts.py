"""
The numbers README.md, EXPERIMENTS.md and MODEL.md quote come from the facts (issue 24).

Each ``<!-- facts: NAME -->`` block is what analysis/docfacts.py makes of
analysis/paper.py and docs/reproduction.json: a number retyped by hand, or a fact
that moved without its prose, fails here.
"""

from pathlib import Path
import subprocess
import sys

from pneumatic_pwm_ctrl.analysis import docfacts, paper
import pytest

REPO = Path(__file__).resolve().parents[1]


def test_every_facts_block_is_current():
    out = subprocess.run([sys.executable, str(REPO / 'scripts' / 'gen_doc_facts.py'), '--check'],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_the_docs_quote_every_paper_table_and_the_measured_summaries():
    names = set()
    for doc in ('README.md', 'docs/EXPERIMENTS.md', 'docs/MODEL.md'):
        names |= {m.group('name') for m in docfacts.BLOCK.finditer((REPO / doc).read_text())}
    assert names == {'paper.VI', 'paper.VII', 'paper.VIII', 'paper.IX', 'paper.X',
                     'measured.E1', 'measured.E7', 'model.figures', 'bench.law_step'}


def test_a_block_follows_its_facts():
    facts = docfacts.load_facts(REPO / 'docs' / 'reproduction.json')
    text = '<!-- facts: measured.E1 -->\nstale\n<!-- /facts -->\n'
    body = docfacts.render_blocks(text, facts)
    mbc7 = facts['metrics']['E1']['MBC7']
    assert 'stale' not in body and f"| MBC7 | {mbc7['rms_mm']:.2f} |" in body
    assert f"{paper.TABLE_VI['SC3']['tnss_hz']:g}" in docfacts.paper_table('VI')
    with pytest.raises(KeyError):
        docfacts.render_blocks('<!-- facts: paper.XI -->\n<!-- /facts -->', facts)
