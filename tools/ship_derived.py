"""Write the generated modules of the built-in models that granfric ships (``granfric/analysis/derived``).

Every module :mod:`granfric.analysis.generated` writes into an empty cache while the first commands run on
each built-in model and preset (``stability``, ``hopf`` with inertia and quasi-static) is derived here from
the sympy model, with nothing shipped, and copied into :data:`granfric.analysis.generated.SHIPPED` as
``<stem>.pygen``; the files there before are removed.  A process that misses one of these modules in its
cache copies the shipped text of the same key instead of deriving it (``tests/analysis/test_shipped_derived.py``
checks that the shipped texts are current and equal to a fresh derivation).  Run it after an edit of a model
file or of the generator:

    make derived        (python tools/ship_derived.py)

With ``--check`` nothing is written: the commands run on an empty cache with the shipped modules, and the
script fails (exit 1, naming them) where a module was derived because none of its key is shipped, or a shipped
module was not used (a stale key).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path


def commands() -> list[list[str]]:
    """The command lines whose derivations are shipped: each paper preset, each preset of each built-in model."""
    from granfric.model.catalog import builtin_models, load_model
    from granfric.model.params import PRESETS

    out = []
    for preset in PRESETS:
        out += [["stability", preset, "--json"],
                ["hopf", preset, "--v-min", "1e-6", "--v-max", "1e-2", "--n", "4", "--json"]]
    for name in builtin_models():
        model = load_model(name)
        for preset, values in model.presets.items():
            V = values.get("V", model.values(preset)["V"])
            band = ["--v-min", repr(V / 10.0), "--v-max", repr(V * 10.0), "--n", "4", "--json"]
            out += [["stability", preset, "--model", name, "--json"],
                    ["hopf", preset, "--model", name, *band],
                    ["hopf", preset, "--model", name, "--quasistatic", *band]]
    return out


def _run_all(cli) -> None:
    """Every command of :func:`commands`, its output discarded."""
    for argv in commands():
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            status = cli(argv)
        print(f"ship_derived: granfric {' '.join(argv)}: exit {status}", flush=True)


def _check(made: list[Path], shipped: Path) -> int:
    """0 when the modules the commands wrote are the shipped ones, text for text, and every shipped one was used."""
    have = {p.stem: p for p in shipped.glob("*.pygen")}
    bad = [f"{p.name}: derived, none of its key is shipped" for p in made if p.stem not in have]
    bad += [f"{p.name}: differs from the shipped text" for p in made
            if p.stem in have and p.read_text(encoding="utf-8") != have[p.stem].read_text(encoding="utf-8")]
    bad += [f"{stem}.pygen: shipped, not used (a stale key)" for stem in sorted(set(have) - {p.stem for p in made})]
    for line in bad:
        print(f"ship_derived --check: {line}")
    print(f"ship_derived --check: {len(made)} modules, {len(bad)} problems" + ("; run make derived" if bad else ""))
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="write nothing; fail where the shipped modules are stale")
    args = ap.parse_args(argv)
    cache = Path(tempfile.mkdtemp(prefix="granfric-derived-"))
    os.environ["GRANFRIC_CACHE_DIR"] = str(cache)
    from granfric.analysis import generated
    from granfric.cli import main as cli

    target = generated.SHIPPED
    if not args.check:
        generated.SHIPPED = cache / "nothing-shipped"          # derive every module from the sympy model
    t0 = time.perf_counter()
    _run_all(cli)
    made = sorted((cache / generated.SUBDIR).glob("*.py"))
    if args.check:
        status = _check(made, target)
        shutil.rmtree(cache, ignore_errors=True)
        return status
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for path in made:
        shutil.copyfile(path, target / f"{path.stem}.pygen")
    size = sum(p.stat().st_size for p in target.iterdir())
    print(f"ship_derived: {len(made)} modules ({size / 1e3:.0f} kB) into {target} in {time.perf_counter() - t0:.0f} s")
    shutil.rmtree(cache, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
