#!/usr/bin/env python3
"""Generate the closed-form exports of the paper's model in derivations/out/ (LaTeX, Python, JSON).

Usage: python derivations/generate.py [--out DIR]

Everything is derived by granfric from the model file ``lzh`` (the closed forms of
any model) and the paper's derivation (its addition, granfric.model.paper_export);
the committed outputs are checked for staleness by tests/model/test_exports.py.
The PDF of the LaTeX is not committed: ``export("pdf", DIR, "lzh")``
(granfric.model.export) writes it next to the .tex when pdflatex is installed.
"""
import argparse
from pathlib import Path

from granfric.model.export import FORMATS, export
from granfric.model.params import paper_model_name

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(Path(__file__).parent / "out"), help="output directory")
    args = ap.parse_args()
    for fmt in FORMATS:
        print(export(fmt, args.out, paper_model_name(False)))
