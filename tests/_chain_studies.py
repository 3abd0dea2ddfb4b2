"""Study text of explicit three-mass chains, for the tests and scripts/adversarial_sweep.py."""

from __future__ import annotations

#: The zip study's parameters, in the order of its ``[vary]`` table.
NAMES = ["m1", "m2", "m3", "k12", "k23", "k13", "b1", "b2", "b3", "c1", "c2", "c3"]


def zip_chain_study(chains, *, name: str | None = None) -> str:
    """An analytic chain study of one chunk whose configurations are ``chains``, each
    ``(masses (3,), (k12, k23, k13), b (3,), c (3,))``, zipped in that order."""
    cols: dict[str, list[float]] = {k: [] for k in NAMES}
    for m, k, b, c in chains:
        for j in range(3):
            cols[f"m{j + 1}"].append(m[j])
            cols[f"b{j + 1}"].append(b[j])
            cols[f"c{j + 1}"].append(c[j])
        for key, v in zip(("k12", "k23", "k13"), k):
            cols[key].append(v)
    lines = ([] if name is None else [f'name = "{name}"']) + [
        'depth = "analytic"', f"chunk_size = {len(chains)}", "[base]", "masses = [1.0, 1.0, 1.0]", "k12 = 1.0",
        "k23 = 1.0", "b = [1.0, 0.0, 0.0]", "c = [1.0, 0.0, 0.0]", "[vary]", 'combine = "zip"']
    lines += [f"{k} = {{ values = [{', '.join(repr(float(x)) for x in v)}] }}" for k, v in cols.items()]
    return "\n".join(lines) + "\n"
