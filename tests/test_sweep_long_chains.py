"""Sweeps of an MJCF base longer than three masses: structures a three-mass chain cannot have.

A collocated chain of n masses has n - 1 MMP pairs; the sweep's structure column names them
even though the three-mass structure code cannot (-1 there), chunks with and without such
names read back as one table, and each row's structure equals ``analyze`` of the same model.
"""

from __future__ import annotations

import textwrap

import pyarrow.compute as pc
import pyarrow.parquet as pq

from physzeros.cli import main
from physzeros.physics.mjcf import load_model
from physzeros.physics.analysis import analyze_mjmodel
from physzeros.algebra.paper import structure_name


def _chain(path, sensor):
    assert main(["generate", "--masses", "1,2,1,1", "--springs", "100,50,80", "--actuator", "1,0,0,0",
                 "--sensor", sensor, "-o", str(path)]) == 0


def test_a_four_mass_sweep_names_three_zero_pairs(tmp_path, capsys):
    _chain(tmp_path / "c4.xml", "1,0,0,0")  # collocated: three MMP pairs
    study = tmp_path / "s.toml"
    study.write_text(textwrap.dedent("""
        depth = "analytic"
        chunk_size = 2
        [base]
        mjcf = "c4.xml"
        [vary]
        spring12 = [50.0, 100.0, 200.0]
    """))
    out = tmp_path / "out"
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    t = pq.read_table(out)
    assert t.num_rows == 3
    assert t["structure"].to_pylist() == ["MMP+MMP+MMP"] * 3
    assert t["structure_code"].to_pylist() == [-1] * 3
    want = structure_name(analyze_mjmodel(load_model(tmp_path / "c4.xml"), name="c4").modal.structure())
    assert want == "MMP+MMP+MMP"
    assert main(["verify", str(out)]) == 0
    capsys.readouterr()


def test_chunks_with_and_without_longer_structures_read_as_one_table(tmp_path, capsys):
    # the sensor on mass 3 gives one MMP pair (the fixed dictionary), collocated gives three (a
    # dictionary with a name added): each folder reads, and so do the chunk files of both together
    files = []
    for name, sensor, want in (("p", "0,0,1,0", "MMP"), ("c", "1,0,0,0", "MMP+MMP+MMP")):
        _chain(tmp_path / f"{name}.xml", sensor)
        study = tmp_path / f"{name}.toml"
        study.write_text(f'depth = "analytic"\nchunk_size = 1\n[base]\nmjcf = "{name}.xml"\n[vary]\nmass2 = [1.0, 2.0]\n')
        out = tmp_path / f"out_{name}"
        assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 0
        col = pq.read_table(out)["structure"]
        counts = pc.value_counts(col.combine_chunks().dictionary_decode()).to_pylist()
        assert counts == [{"values": want, "counts": 2}]
        files += sorted(str(f) for f in out.rglob("*.parquet"))
    both = pq.ParquetDataset(files).read()["structure"]
    assert sorted(both.to_pylist()) == ["MMP", "MMP", "MMP+MMP+MMP", "MMP+MMP+MMP"]
    capsys.readouterr()
