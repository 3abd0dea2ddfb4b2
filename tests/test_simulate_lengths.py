"""Records of different lengths stepped in one MuJoCo batch: the twin tests against ``simulate``.

``simulate_models`` and ``simulate_many`` take a list of inputs of their own
lengths and step the batch in one rollout call per group of similar lengths
(``Batch.rollout(ids=...)``: the other rows of the batch untouched). Each
record must be the bits of one ``simulate`` of its own, for RK4, Euler and
implicitfast, per-model timesteps, per-simulation fields, one call per
distinct length and calls that step short records far beyond their end;
``simulate_grouped`` (one batch per data layout) must equal its twin (a new
batch per group of similar lengths, padded) and ``simulate``; divergence
anywhere in a record must still raise, naming its simulation.
"""

from __future__ import annotations

import copy
import itertools
import warnings

import mujoco
import numpy as np
import pytest

import _verdict_models as vm
from physzeros.errors import InputError, ModelError
from physzeros.physics import simulate as sm
from physzeros.physics.mjcf import MujocoWarning, load_model_string
from physzeros.validate.experiment import simulate_grouped
from test_linearize_scratch import _chains
from test_simulate_scratch import _group as _models, _same  # chains of their own timesteps; all fields equal




def _other_layout(n: int, seed: int):
    """5-mass grounded chains: another data layout than _models'."""
    rng = np.random.default_rng(seed)
    return [load_model_string(vm.chain(list(rng.uniform(0.5, 2.0, 5).round(4)), list(rng.uniform(50, 150, 4).round(2)),
                                       ground=float(rng.uniform(20, 80)), timestep=float(rng.uniform(1e-3, 3e-3))))
            for _ in range(n)]


#: (call, per_sim) costs of a rollout call: one call per distinct length (no step beyond any record), the default,
#: and calls so dear that short records are stepped far beyond their ends (then cut)
COSTS = [(0.0, 0.0), None, (500.0, 50.0)]


@pytest.fixture(params=COSTS, ids=["per-length", "default", "padded"])
def costs(request, monkeypatch):
    if request.param is not None:
        monkeypatch.setattr(sm, "CALL_STEPS", request.param[0])
        monkeypatch.setattr(sm, "SIM_STEPS", request.param[1])
    return request.param


@pytest.mark.parametrize("integrator", [None, "Euler", "implicitfast"])  # None: the models' own RK4
@pytest.mark.parametrize("lengths", [[37, 12, 80, 12, 55, 13, 81, 37], [1, 2, 3, 4, 5, 6], [40] * 5, [66]],
                         ids=["mixed", "distinct", "equal", "one"])
def test_models_of_own_lengths_equal_simulate(lengths, integrator, costs):
    ms = _models(len(lengths), 7)
    rng = np.random.default_rng(len(lengths))
    inputs = [rng.standard_normal(n) for n in lengths]
    calls: list = []
    stepped: list = []
    plain = sm.mj_batch.Batch.rollout

    def counted(self, nstep, control, *args, **kwargs):
        calls.append(nstep)
        stepped.append(len(control))  # the call's own records only
        return plain(self, nstep, control, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sm.mj_batch.Batch, "rollout", counted)
        rs = sm.simulate_models(ms, inputs, integrator=integrator, nthread=1, input_kind="probe")
    assert [r.n_steps for r in rs] == lengths
    # the calls' lengths: one per distinct length when calls are free, one for all when they are dear
    if costs == COSTS[0]:
        assert calls == sorted(set(lengths))
    elif costs == COSTS[-1]:
        assert calls == [max(lengths)]
    assert calls == sorted(set(calls)) and calls[-1] == max(lengths) and set(calls) <= set(lengths)
    assert sum(stepped) == len(lengths)  # each record stepped in one call, from rest
    for r, m, u in zip(rs, ms, inputs):
        assert _same(r, sm.simulate(m, u, integrator=integrator, input_kind="probe"))


@pytest.mark.parametrize("nthread", [1, 2])
@pytest.mark.parametrize("integrator", ["RK4", "Euler", "implicitfast"])
def test_fields_of_own_lengths_equal_copies(integrator, nthread, costs):
    base = load_model_string(_chains(1, 3)[0])
    lengths = [50, 9, 120, 50, 51, 10, 119]
    rng = np.random.default_rng(5)
    mass = np.tile(base.body_mass, (len(lengths), 1))
    mass[:, 1:] *= rng.uniform(0.5, 2.0, (len(lengths), base.nbody - 1))
    kt = np.tile(base.tendon_stiffness, (len(lengths), 1)) * rng.uniform(0.5, 2.0, (len(lengths), base.ntendon))
    inputs = [rng.standard_normal(n) for n in lengths]
    rs = sm.simulate_many(base, inputs, body_mass=mass, tendon_stiffness=kt, integrator=integrator, nthread=nthread)
    for i, (r, u) in enumerate(zip(rs, inputs)):
        mi = copy.copy(base)
        mi.body_mass[:] = mass[i]
        mi.tendon_stiffness[:] = kt[i]
        mujoco.mj_setConst(mi, mujoco.MjData(mi))
        assert _same(r, sm.simulate(mi, u, integrator=integrator)), f"simulation {i}"


@pytest.mark.parametrize("nthread", [1, 2])
def test_grouped_mixed_layouts_equal_simulate_and_twin(nthread, costs):
    ms = _models(6, 11) + _other_layout(4, 12)
    order = [0, 6, 1, 7, 2, 3, 8, 4, 9, 5]  # the layouts interleaved
    ms = [ms[i] for i in order]
    rng = np.random.default_rng(nthread)
    inputs = [rng.standard_normal(int(n)) for n in rng.integers(20, 90, len(ms))]
    inputs[3] = inputs[3][:20]  # two of one length across the layouts
    inputs[4] = rng.standard_normal(20)
    got = simulate_grouped(ms, inputs, nthread=nthread)
    twin = simulate_grouped(ms, inputs, nthread=nthread, one_batch=False)
    for r, t, m, u in zip(got, twin, ms, inputs):
        want = sm.simulate(m, u)
        assert _same(r, want) and _same(t, want)


def test_grouped_fields_equal_twin_and_copies(costs):
    base = load_model_string(_chains(1, 4)[0])
    rng = np.random.default_rng(9)
    n = 9
    fields = {"jnt_stiffness": rng.uniform(0.0, 20.0, (n, base.njnt)),
              "tendon_stiffness": np.tile(base.tendon_stiffness, (n, 1)) * rng.uniform(0.5, 2.0, (n, base.ntendon))}
    inputs = [rng.standard_normal(int(k)) for k in rng.integers(15, 70, n)]
    got = simulate_grouped(base, inputs, fields=fields)
    twin = simulate_grouped(base, inputs, fields=fields, one_batch=False)
    for i, (r, t, u) in enumerate(zip(got, twin, inputs)):
        mi = copy.copy(base)
        mi.jnt_stiffness[:] = fields["jnt_stiffness"][i]
        mi.tendon_stiffness[:] = fields["tendon_stiffness"][i]
        want = sm.simulate(mi, u)
        assert _same(r, want) and _same(t, want)
    assert simulate_grouped(base, [], fields={k: v[:0] for k, v in fields.items()}) == []


def _cost(lengths, ends, call, per_sim) -> float:
    total, start = 0.0, 0
    for end in ends:
        k = int(((lengths > start) & (lengths <= end)).sum())
        total += call + k * (per_sim + end)
        start = end
    return total


@pytest.mark.parametrize("seed", range(6))
def test_length_groups_are_the_cheapest_calls(seed):
    # the dynamic programme against every choice of ends among the distinct lengths (2^(D-1) of them)
    rng = np.random.default_rng(seed)
    lengths = rng.integers(5, 40, int(rng.integers(2, 14)))
    call, per_sim = float(rng.uniform(0, 20)), float(rng.uniform(0, 2))
    v = np.unique(lengths).tolist()
    ends = sm._length_groups(lengths, call=call, per_sim=per_sim)
    assert ends == sorted(set(ends)) and set(ends) <= set(v) and ends[-1] == v[-1]
    brute = min(_cost(lengths, [*inner, v[-1]], call, per_sim)
                for r in range(len(v)) for inner in itertools.combinations(v[:-1], r))
    # the same sums in other orders: equal to a few ulps of the total
    assert _cost(lengths, ends, call, per_sim) == pytest.approx(brute, rel=1e-12)
    # free calls: one per distinct length (any merge would step a record beyond its end)
    assert sm._length_groups(lengths, call=0.0, per_sim=0.0) == v
    assert sm._length_groups(np.full(4, 17)) == [17]


# Euler on the case's third chain at dt = 0.05 s: a record from an impulse raises from 14 steps on (MuJoCo's
# bad-qacc warning; test_divergence_threshold_of_the_case); at dt = 0.002 s every chain here is stable
_UNSTABLE_FROM = 14


def _divergence_case(bad_length: int, others: list[int]):
    ms = _models(len(others) + 1, 21)
    for m in ms:
        m.opt.timestep = 0.002
    ms[2].opt.timestep = 0.05
    ms[2].body_mass[1:] = 1.0  # all three tied at 1 kg, so that the threshold below is this model's
    ms[2].tendon_stiffness[:2] = 300.0
    lengths = others[:2] + [bad_length] + others[2:]
    inputs = []
    for n in lengths:
        u = np.zeros(n)
        u[0] = 1.0
        inputs.append(u)
    return ms, inputs


def test_divergence_threshold_of_the_case():
    ms, inputs = _divergence_case(_UNSTABLE_FROM - 1, [5, 30, 60])
    sm.simulate(ms[2], inputs[2], integrator="Euler")
    u = np.zeros(_UNSTABLE_FROM)
    u[0] = 1.0
    with pytest.warns(MujocoWarning), pytest.raises(ModelError, match="diverged"):
        sm.simulate(ms[2], u, integrator="Euler")


@pytest.mark.parametrize("bad_length,others", [(25, [5, 10, 60, 80]),  # among shorter and longer ones
                                               (200, [5, 10, 60, 80]),  # diverges early, the longest
                                               (40, [50, 60, 70, 80])],  # the shortest
                         ids=["middle", "longest", "shortest"])
def test_divergence_anywhere_is_an_error(bad_length, others, costs):
    ms, inputs = _divergence_case(bad_length, others)
    with pytest.warns(MujocoWarning), pytest.raises(ModelError, match=r"simulation 1 of 5 simulations \(first: 2\) diverged.*timestep 0.05 s"):
        sm.simulate_models(ms, inputs, integrator="Euler", nthread=1)
    # the record that stops short of the threshold passes, the others beside it, also where its call steps it on
    # beyond its end into the divergence (then it is stepped again alone, for its own length: simulate's answer;
    # MuJoCo's warning of the steps beyond its end still shows)
    ms, inputs = _divergence_case(_UNSTABLE_FROM - 1, others)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MujocoWarning)
        rs = sm.simulate_models(ms, inputs, integrator="Euler")
    for r, m, u in zip(rs, ms, inputs):
        assert _same(r, sm.simulate(m, u, integrator="Euler"))


def test_a_record_diverging_only_beyond_its_end_is_simulates_answer():
    # at the default costs a 16-step record beside a 17-step one is stepped 17 steps in one call; the model
    # (RK4 at dt = 0.4 s) diverges at its 17th step: simulate() of its 16 steps passes, and so must the batch,
    # with simulate's bits; the twin (padded batches, one_batch=False) still raises there, as it always did
    ms = _models(2, 7)
    ms[0].opt.timestep = 0.4
    ms[1].opt.timestep = 1e-3
    rng = np.random.default_rng(0)
    u, v = rng.standard_normal(16), rng.standard_normal(17)
    longer = np.concatenate([u, [u[-1]]])  # its input held at its last value for the 17th step, as in the batch
    with pytest.warns(MujocoWarning), pytest.raises(ModelError, match="diverged"):
        sm.simulate(ms[0], longer)
    assert sm._length_groups(np.array([16, 17])) == [17]  # (one call: the case steps the short record beyond)
    want = [sm.simulate(m, x) for m, x in zip(ms, (u, v))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MujocoWarning)  # (MuJoCo's, of the steps beyond its end)
        for got in (sm.simulate_models(ms, [u, v]), simulate_grouped(ms, [u, v])):
            assert all(_same(r, w) for r, w in zip(got, want))
        with pytest.raises(ModelError, match=r"\(first: 0\) diverged"):
            simulate_grouped(ms, [u, v], one_batch=False)


def test_inputs_of_own_lengths_are_checked():
    ms = _models(3, 2)
    with pytest.raises(InputError, match=r"u\[1\] contains non-finite values"):
        sm.simulate_models(ms, [np.ones(5), np.array([1.0, np.nan]), np.ones(3)])
    with pytest.raises(InputError, match=r"u\[2\] must have shape \(n_steps,\) with no empty axis"):
        sm.simulate_models(ms, [np.ones(5), np.ones(4), np.ones(0)])
    with pytest.raises(InputError, match="u has 2 rows but there are 3 models"):
        sm.simulate_models(ms, [np.ones(5), np.ones(4)])
    with pytest.raises(InputError, match="body_mass must have shape"):
        sm.simulate_many(ms[0], [np.ones(5), np.ones(4)], body_mass=np.ones((3, ms[0].nbody)))
    m = copy.copy(ms[0])
    m.actuator_ctrllimited[0] = 1
    m.actuator_ctrlrange[0] = (-1.0, 1.0)
    with pytest.raises(InputError, match="ctrlrange"):
        sm.simulate_many(m, [np.ones(5), np.full(3, 2.0)])


@pytest.mark.parametrize("one_batch", [True, False])
def test_grouped_refuses_inputs_that_do_not_match_the_models(one_batch):
    # one batch per layout groups the models and the twin the inputs: a count that differs dropped records
    # silently (2 responses for 3 inputs) or raised an IndexError; both must name the mismatch
    ms = _models(2, 3)
    rng = np.random.default_rng(2)
    inputs = [rng.standard_normal(n) for n in (30, 40, 50)]
    for models, us in ((ms, inputs), (ms[:1], inputs), (ms, inputs[:1])):
        with pytest.raises(InputError, match=f"{len(us)} inputs for {len(models)} models: give one input per model"):
            simulate_grouped(models, us, one_batch=one_batch)
    base = ms[0]
    rows = {"jnt_stiffness": rng.uniform(0.0, 20.0, (3, base.njnt))}
    for us in (inputs[:2], inputs + inputs[:1]):  # fewer and more inputs than rows
        with pytest.raises(InputError, match=r"fields\['jnt_stiffness'\] has shape \(3, .*one row per input"):
            simulate_grouped(base, us, fields=rows, one_batch=one_batch)


def test_divergence_at_the_first_dof_is_an_error_in_every_batch():
    # Batch.warning[:, w] is (lastinfo, number): lastinfo is the DoF MuJoCo found bad, 0 for the first. Read
    # as the count, a batch missed a divergence there: its records stop and repeat their last sample, and
    # the frozen record passed as a response where simulate raises
    ms = _models(2, 7)
    bad = ms[0]
    bad.opt.timestep = 0.4  # RK4 far beyond its stable range: bad qacc at DoF 0 within 20 steps
    ms[1].opt.timestep = 1e-3
    u = np.random.default_rng(0).standard_normal(20)
    with pytest.warns(MujocoWarning), pytest.raises(ModelError, match="diverged"):
        sm.simulate(bad, u)
    b = sm.mj_batch.Batch(bad, 1, 1)  # the case's warning: at DoF 0 (what the batch must see as a count)
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    with pytest.warns(MujocoWarning):
        b.rollout(u.size, u[None, :, None], record=("sensordata",))
    assert b.warning[0, int(mujoco.mjtWarning.mjWARN_BADQACC)].tolist() == [0, 1]
    calls = [lambda: sm.simulate_many(bad, np.stack([u, u])),
             lambda: sm.simulate_many(bad, [u, u[:15]]),
             lambda: sm.simulate_models(ms, [u, u]),
             lambda: sm.simulate_models(ms, [u, u[:12]]),
             lambda: simulate_grouped(ms, [u, u[:12]]),
             lambda: simulate_grouped(ms, [u, u[:12]], one_batch=False)]
    for call in calls:
        with pytest.warns(MujocoWarning), pytest.raises(ModelError, match=r"\(first: 0\) diverged"):
            call()
