"""The walls between layers: pure entry points load no heavy module, and CLI outputs stay byte for byte.

Import-linter checks the static imports (``lint-imports``, in CI); these tests
check what a user's process actually loads, in a fresh interpreter each.
"""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from physzeros.cli import main

HEAVY = ("mujoco", "matplotlib", "pyarrow", "dask", "distributed")
GOLDEN = Path(__file__).parent / "golden"
MODELS = Path(__file__).resolve().parents[1] / "models"


def _loaded(code: str) -> list[str]:
    probe = f"import sys\n{code}\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return out.stdout.split()


@pytest.mark.parametrize(
    "code",
    [
        "import physzeros",
        "import physzeros.algebra.modal, physzeros.algebra.paper, physzeros.algebra.locus, physzeros.algebra.placement",
        "import physzeros.identify",
        "import physzeros.records",
        "import physzeros.validate.comparison",
        "from physzeros import ModalModel, paper_view; ModalModel([0.0, 1.0, 2.0], [1.0, -0.4, 4.0]).zeros()",
        "import contextlib, io\nfrom physzeros.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()): main(['locus', '--kappa=-0.5', '--eta', '0.5', '--points', '10', '--json'])",
    ],
)
def test_pure_entry_points_load_no_heavy_module(code):
    assert _loaded(code) == []


@pytest.mark.parametrize(
    "call, absent",
    [
        # scipy.signal cost 0.7-0.9 s of `physzeros validate`'s start (scripts/bench_startup.py); the
        # identifier's recursions are numpy's (physzeros.identify.recursion), and python-control (which
        # imports scipy.signal) is for the algebra's optional cross-checks only
        ("from physzeros.validate import validate\nr = validate(MODEL)\nassert r.verdict, r",
         ("scipy.signal", "control")),
        # scipy.optimize (0.1-0.2 s to import) serves the damped zero tracking and damped identification:
        # `physzeros analyze` of an undamped model took 0.88 s with it, 0.68 s without (median of 5,
        # 2-core machine)
        ("from physzeros.physics.analysis import analyze\na = analyze(MODEL)\nassert a.modal.n_modes == 3",
         ("scipy.optimize",)),
    ],
    ids=["validate", "analyze"],
)
def test_an_undamped_model_loads_only_what_it_needs(call, absent):
    probe = (f"import sys\nMODEL = {str(MODELS / 'case_a_top_two_mmp.xml')!r}\n{call}\n"
             f"print(' '.join(m for m in {absent!r} if m in sys.modules))")
    assert _probe(probe) == []


def _probe(code: str) -> list[str]:
    """The words ``code`` prints in a fresh interpreter (which must exit 0)."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-500:]
    return out.stdout.split()


def test_the_lazy_root_still_gives_every_export():
    # the names resolve on first access, to the objects of their homes
    out = subprocess.run(
        [sys.executable, "-c", "import physzeros; print(physzeros.Analysis.__module__, physzeros.to_xml.__module__)"],
        capture_output=True, text=True, check=True,
    )
    assert out.stdout.split() == ["physzeros.physics.analysis", "physzeros.physics.build"]


def _cli_json(capsys, argv: list[str]) -> str:
    assert main(argv) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", ["analyze", "validate"])
def test_json_of_the_shipped_models_is_byte_identical_to_the_recorded_one(capsys, command):
    # recorded from the flat layout before the redesign; a deliberate change of the
    # JSON contract re-records it (python3 -m physzeros COMMAND models/ --json)
    want = (GOLDEN / f"{command}.json").read_text()
    got = _cli_json(capsys, [command, str(MODELS), "--json"])
    if got != want:
        first = next(i for i, (a, b) in enumerate(zip(got.splitlines(), want.splitlines())) if a != b)
        pytest.fail(f"{command} --json differs from tests/golden/{command}.json from line {first + 1}: "
                    f"{got.splitlines()[first]!r} vs {want.splitlines()[first]!r}")


@pytest.mark.parametrize("argv, digest", sorted(json.loads((GOLDEN / "locus_sha256.json").read_text()).items()))
def test_locus_json_is_byte_identical_to_the_recorded_one(capsys, argv, digest):
    got = _cli_json(capsys, argv.split())
    assert hashlib.sha256(got.encode()).hexdigest() == digest, argv
