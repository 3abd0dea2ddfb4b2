"""Benchmark physzeros.validate: time, accuracy and steps per validation, and batch throughput.

Usage: python scripts/bench_validate.py [--repeat R] [--chains N] [--quick] [--stages] [--rollout] [--python]

Prints four tables (timings are medians of R repeats, in this process, after import):

(a) every shipped model (models/*.xml) at its own timestep: steps, ms per
    ``validate(path)`` (MJCF load included), errors omega / residue / zeros;
(b) steps against accuracy: the shipped models at ``dt = x / omega_max`` for
    x = omega_max * dt in {0.02, 0.05, 0.1, 0.2, 0.3} and records of 2 and 3
    periods of the slowest mode: median steps, worst errors, agree count, median
    ms; and the setting of fewest steps that meets the targets (noise-free RK4:
    omega 1e-9, residues 1e-8 of the largest, zeros 1e-8 relative, every model agrees);
(c) ``validate_many`` on N seeded random 3-mass chains at that setting (each
    chain's timestep x / its omega_max), with 1 and 2 worker processes:
    validations/s, the share of the workers' core-time spent inside MuJoCo's
    stepping (the batch rollouts alone, timed separately on one thread), agree
    count, and the speed-up over a plain loop of ``validate_mjmodel`` in this
    process (the baseline, the same records; its results must be equal), the
    CPU time per validation (this process and the workers) and the 1-minute
    load average (other processes on the machine share its cores); and issue 12's goal 1,
    the time on 2 workers over MuJoCo's stepping time of the same records on 2 cores
    (target <= 2). Five settings, interleaved round by round (medians of R rounds after a
    warm-up round): 1 and 2 workers "before" (:func:`before_reuse_pass`: the twins of issue
    12's reuse pass outside the identifier) and "now", and 2 workers on a pool kept across
    the calls (``ValidationPool``, forked in the warm-up round; its live workers' CPU is
    counted with psutil). Later passes added "physics twins" (:func:`physics_twins`), a fresh
    pool per call, and "before 2-worker" (:func:`before_pool_pass`); the goal-1 lines also give
    the ratios against the rollouts alone, their batches made beforehand, and against MuJoCo
    stepping the records on 2 threads at once (``stepping_time(threads=2)``). :func:`old_path`
    (the previous pass's twins: a fresh ``MjData`` per linearisation, the minimal form
    recomputed at each use) stays for reruns of those figures;
(d) the cost of the experiment's design (issue 9): per validation of the
    chains of (c), the CPU ms of the design (amplitude from the model's
    length scales) against the whole validation; per hand-written model
    linear only near qpos0, the ms of its record with the superposition check
    (three records in one batch, more tries when one fails) against one plain
    record, and the whole validation; and the longer records that resolve
    close modes, lift a stiff mode or cover a long chain (steps, ms, verdict);
(e) with ``--stages`` instead of (c) and (d): the analytic and comparison stages of
    (c)'s chains (``from_matrices`` with the minimal form and the undecided test,
    ``paper_view``, ``compare_many``, ``validation_of``, and the whole
    ``validate_many(workers=1)``), CPU ms per validation, :func:`before_lean_compare`
    ("before") against the code as shipped, interleaved round by round; then goal 1 on
    2 workers, each setting on a kept pool of its own;
(f) with ``--rollout`` instead of (c) and (d): issue 12's one batch per layout, ``simulate_grouped`` on
    (c)'s chains' designed inputs and ``validate_many(workers=1)``, :func:`before_one_batch_pass` (the
    twin: a new batch per group of similar lengths, padded) against as shipped, interleaved round by
    round: this process's CPU ms, and the CPU ms and calls inside ``mujoco.batch.Batch.rollout``; and
    the ``simulate_grouped`` calls (``fields=``) of ``bench_sweep.py``'s validate study, replayed.
(g) with ``--python`` instead of (c) and (d): each stage of ``validate_many(workers=1)``'s chunk
    (its own calls in its order, inside its warning log and one BLAS thread), CPU ms per
    validation, :func:`before_python_pass` ("before") and :func:`before_second_python_pass`
    ("before 2nd") against the code as shipped, interleaved round by round (the order turned
    each round), and whether the analyses, designs and validations are equal.

Profile of ``validate_many(workers=1)``, cProfile, 200 random 3-mass chains at
omega_max dt = 0.3, 2 periods, ms per validation (share), the old path against
the new in one process at load 2.7, 2-core machine:

==============================  ==============  ==============
stage                           old path        new path
==============================  ==============  ==============
linearisation (analyze_mjmodel) 3.02 (29.7 %)   1.69 (23.5 %)
experiment design               1.19 (11.8 %)   0.58 (8.0 %)
simulation                      1.40 (13.8 %)   0.99 (13.8 %)
identification                  2.07 (20.4 %)   1.66 (23.2 %)
comparison and verdict          2.43 (24.0 %)   2.23 (31.1 %)
total                           10.14           7.16
==============================  ==============  ==============

The linearisation's fresh ``MjData`` and its first ``mj_forward`` cost 0.9 ms
(the wrapper's views and the first touch of its arena) of a 2 ms analysis; the
minimal form of the analytic model was computed four times per validation. The
remaining per-model work is spread thin (numpy reductions over model fields,
from_matrices 0.17 ms, paper_view 0.11 ms, the simulation's model copy 0.25 ms).
On 2 workers the CPU per validation is 3-4 ms above 1 worker's: each call forks
a fresh pool, and the copy-on-write faults of both processes after the fork
cost more than the fork itself (an empty pool: 14 ms wall, 20 ms CPU; a kept
pool measured 14 % less wall time on 200 chains at load 3.3, not built here).

Issue 12's reuse pass outside the identifier (profile first: cProfile of
``validate_many(workers=1)`` on the 200 chains, ms per validation, the twins
(:func:`before_reuse_pass`) against the new path in one process at load 4.1,
2-core machine; the load inflates both columns alike):

==============================  ==============  ==============
stage                           before          now
==============================  ==============  ==============
linearisation (analyze_mjmodel) 3.14 (35.2 %)   2.09 (25.2 %)
experiment design               0.63 (7.0 %)    0.69 (8.3 %)
simulation                      1.05 (11.8 %)   1.23 (14.9 %)
identification                  1.85 (20.7 %)   2.77 (33.4 %)
comparison                      1.98 (22.2 %)   1.13 (13.6 %)
verdict (validation_of)         0.26 (2.9 %)    0.36 (4.3 %)
total                           8.93            8.29
==============================  ==============  ==============

(The identification is unchanged code: its swing is the load's; a second pair at
load 4.2 gave comparison 2.9-3.9 against 1.0-1.5 ms.) What made the difference:
``ModalModel.minimal()`` ran 11 times per sweep configuration and 4-5 times per
validation, each a new model; it is now computed once per model (a memo on the
frozen model), a model that is its own minimal form is returned itself, and the
reduction behind it is shared with ``cancelled_omegas()``. The comparison's
perturbation moves (the zeros' standard errors: one move per parameter; the
structure check: two) were 15-20 small N(S) per record, each solved through
Python-float loops; ``compare_many`` builds every record's moves as arrays and
solves them in one ``S_roots_rows`` call per chunk (the numerator's sums and
the quadratic formula on columns of rows, the same bits). A kept pool
(``ValidationPool``) saves each call's fork and copy-on-write faults: 6.85 ->
6.10 CPU ms per validation on 2 workers at load 3.1.

Issue 12's lean pass on the analytic and comparison side (``--quick --stages --repeat 7``, (e):
CPU ms per validation, 200 chains, :func:`before_lean_compare` (the code it replaces) against
the new path in one process, interleaved, medians of 7 rounds, load 1.8, 2-core machine):

====================================  ==============  ==============
stage                                 before          now
====================================  ==============  ==============
from_matrices, minimal, undecided     0.315           0.278
paper_view                            0.070           0.059
compare_many                          0.336           0.136
validation_of                         0.148           0.012
the four                              0.87            0.48
validate_many(workers=1), all         3.59            3.18
====================================  ==============  ==============

The first stage alone, 15 interleaved rounds at load 1.7: 330 -> 256 us (best), 343 -> 284
(median). Goal 1 in the same run, each setting on a kept pool of its own (2 workers): 426 ->
480 validations/s, CPU 4.55 -> 4.00 ms per validation, wall ratio to MuJoCo's stepping on 2
cores 5.65 -> 5.02, CPU ratio 5.48 -> 4.82 (target 2; MuJoCo 0.83 ms per record). The profile
first (cProfile of ``validate_many(workers=1)``, 200 chains): the comparison's 0.30 s under the
profiler was ``_zero_errors`` and ``_zero_std`` (1,200 ``match_zeros``, each a
``linear_sum_assignment`` on a 4 x 4 distance matrix, and 5,600 ``Zero`` objects for the moves'
zeros), the structure check's 2,400 ``structure_of_roots``, and numpy reductions on 3-element
arrays; ``validation_of`` was the identified model's response (``y_fit``) for every record,
read only when a comparison fails; ``undecided()`` was 20-odd numpy calls on 2 x 3 arrays for the
roots' rounding bounds. What changed, each tested bit for bit against the code it replaces
(tests/test_compare_lean.py):

- ``compare_many`` compares each record in Python floats (``_compare_lean``; ``compare`` keeps
  ``_compare``, the twin). A pairing is decided without ``linear_sum_assignment`` where each
  element's nearest partner is nearer by 1e-9 of the largest distance than its next (the
  assignment's unique optimum whatever the rounding; else the assignment runs). The chunk's
  zeros' standard errors (``_zero_stds``: every move's zeros against the record's on one
  array of numpy's complex abs, squares summed in the moves' order) and structure checks
  (``_structures_moved``: counts of each root kind) are computed for the chunk at once, and
  the identified models' own N(S) join the moves' ``S_roots_rows`` batch.
- ``Validation.y_fit`` is computed on first read (a cached property: an agreement never pays
  for it, nor pickles it back from a worker); ``ModalModel.S_roots()`` is memoised per model
  (the analysis's undecided test and the comparison both ask); ``paper_view`` computes the
  special values of alpha_v once; ``ModalModel._trusted`` builds ``from_matrices``' and
  ``minimal()``'s models with ``__post_init__``'s checks in Python floats; the roots' rounding
  bounds of one model sum their real parts in Python floats (``_rounding_bounds_of``: 56 -> 16
  us), and ``minimal()``'s pair test too (``_pair_delta_of``).

Per 200 validations (cProfile's counts, before_lean_compare against now): function calls 772k ->
663k, numpy ``reduce`` 30,398 -> 24,422, ``np.array`` 15,474 -> 10,023,
``linear_sum_assignment`` 1,400 -> 0, dataclass constructions in the comparison 5,600 -> 1,600.
(cProfile's times overstate Python-float code, each generator a call: the table above is
measured without it.) What is left of these
four stages (0.48 ms) is mostly ``from_matrices`` (eigh, the residues and their rounding
bounds, the Markov degree: 0.16 ms, BLAS products whose bits Python's sums would not keep),
``minimal()`` and ``undecided()`` (0.1 ms), ``compare_many``'s per-record assembly (0.14 ms)
and ``paper_view``'s numpy on 0-d arrays (0.06 ms; ``paper_views`` does a chunk at once).

Issue 12's batched physics pass (profile first: cProfile of
``validate_many(workers=1, nthread=1)`` on the 200 chains, ms per validation,
the twins (:func:`physics_twins`) against the new path, interleaved in one
process at load 2.5, 2-core machine; the identifier and the comparison are
other helpers' and unchanged here):

==============================  ==============  ==============
stage                           physics twins   now
==============================  ==============  ==============
linearisation (M, K, b, c)      0.76 (12.6 %)   0.19 (4.4 %)
modal model, paper view         0.94 (15.6 %)   0.84 (19.8 %)
experiment design               0.60 (10.0 %)   0.27 (6.4 %)
simulation                      1.05 (17.4 %)   0.75 (17.7 %)
  of which MuJoCo's rollout     0.59 (9.8 %)    0.56 (13.4 %)
identification                  1.54 (25.5 %)   1.24 (29.4 %)
comparison                      0.82 (13.6 %)   0.70 (16.6 %)
verdict (validation_of)         0.26 (4.3 %)    0.23 (5.5 %)
total                           6.04            4.22
==============================  ==============  ==============

Without the profiler (CPU ms per validation, medians of 4 interleaved rounds,
load 2.4): linearisation 0.444 -> 0.152, design 0.358 -> 0.174, simulation
outside MuJoCo's rollout 0.362 -> 0.110 (rollout 0.575); the three together
1.16 -> 0.44. What made the difference: the chunk's models of one layout are
linearised together (``linearize_many``: the checks read each field once for
all of them, stacked; every model's 19 central-difference states are one
``mujoco.batch`` forward pass, 37 us a model, MuJoCo's own cost; b, c and M
read for the stack where they share one sparsity pattern); the design reads
each layout's geometry, linearity and mass-normalised modes once
(``design_many``); the simulation prepares its models in scratch models kept
per thread (``Batch.get_model`` into an existing model of the layout, 3 us,
instead of ``copy.copy``, 0.18 ms, the Python wrapper's). Every fast path
falls back to its twin for what its stacked checks do not clear, so every
refusal keeps its words; each is twin-tested bit for bit. A forked worker's
first chunk costs about 0.2 s CPU more than later ones (copy-on-write faults
at 18 us each here, 2,600 of them for a small chunk), so a fresh pool per call
costs 1.0-1.3 ms per validation on 200 chains: ``validate_many`` without
``pool=`` now runs on a default pool kept across calls and forked again
whenever this process's code changed (``_code_state``). ``bench_validate.py
--quick --repeat 3`` (2-core machine), CPU ms per validation, physics twins /
now: 1 worker 3.60 / 2.90 (load 2.3), 3.95 / 3.00 (load 3.1) and 3.75 / 2.80
(load 1.3, the quietest run); 2 workers, fresh pool per call / default pool:
5.75 / 4.30, 5.35 / 3.75 and 5.55 / 3.60 (now on a fresh pool: 5.05, 5.05,
4.90). Goal 1, wall-time ratio: 7.49 / 6.11, 7.96 / 5.97 and 7.01 / 3.93 (549
validations/s); the CPU ratio to MuJoCo's one-thread stepping: 6.67 / 4.99,
4.02 / 2.82 and 5.98 / 3.88 (MuJoCo's stepping measured 0.85, 1.33 and 0.93
ms per record in those runs: the load moves it).

Issue 12's batched modal stage (``scripts/bench_modal_many.py``: CPU us per model, the loop
against the stacked path interleaved in one process, medians of 7 rounds, 200 chains, load 2.2,
2-core machine): ``from_matrices`` 188 -> 22 (``ModalModel.from_matrices_many``), the modal stage
of ``analyze_many`` (the modal model, its minimal form and the undecided test) 298 -> 112,
``analyze_many`` 479 -> 321, ``validate_many(workers=1)`` 2076 -> 1987; a second run at load 3.0-3.4:
186 -> 22, 274 -> 110, 463 -> 294, 2170 -> 1906; every result equal as bytes (and
``bench_validate.py --quick``'s "== loop" column yes in every setting). The profile first (cProfile of ``validate_many(workers=1)``): ``_modal_of`` was the largest
single stage, 0.217 of 0.936 s, and unprofiled ``from_matrices`` was 180 us a model of Python-level
steps on 3 x 3 arrays (the eigen-solve itself 13 us). ``analyze_many`` now builds a chunk's models
of one size together: the network's tests elementwise on the stack (its ground springs summed in
its order), one LAPACK ``dsygvd`` per model (``scipy.linalg.eigh``'s own call, without its
wrapper), the residues, their rounding bounds and the Markov degree as stacked ``matmul`` (numpy
multiplies each matrix of a stack as alone, by the same BLAS kernel in the same layout; Python's
sums or ``einsum`` would not keep the bits) and ``_trusted``'s checks for the stack. A model whose
steps are not all the common ones (not finite, M not diagonal, K no spring network or with a weak
coupling, two free groups, a spread beyond eigh's, the degree undecided, an overflow) is
``from_matrices`` itself in its turn, so every refusal and issue-13 rule keeps its words; the
tree's steps are the model's own calls. What is left of the stage (90 us a model) is
``minimal()``'s reduction, ``S_roots()`` and ``undecided()``, per model.

Issue 12's pass on the cost of 2 workers (measured first; 200 chains, CPU ms per model, 2-core
machine at load 2-4 from other sessions). A warm worker given the same chunk again costs what
this process does (1.9 against 2.2 in that run); the first task after a fork costs 2.9. The
transfers are 0.1-0.17 ms to unpickle each ``MjModel`` in the worker, 0.075 ms to pickle each
``Validation`` (4.7 KB) and 0.1 ms per validation in this process. Two processes at once each
take 2.3-2.8 ms per model against 1.95 alone: that contention is most of what 2 workers add
here. Each chunk cost about 15-20 ms (CPU ms per validation, one process, load 2: 2.15 on one
chunk of 200, 2.41 on 4 of 50, 2.84 on 8 of 25). Most of it was a fresh ``MjData`` each
``mujoco.batch.Batch`` makes at its first bind or record, for field shapes only (0.6-1 ms, one
per length group and chunk). And the default pool was forked again at the 2nd and 3rd calls,
because the identifier's memos grew (``_GELSD_WORK``, ``_POLY``). Kept: ``mjcf.new_batch`` (a
template data kept per thread and layout: 2.04 -> 1.95, 2.20 -> 2.03 and 2.44 -> 2.22 on 1, 4
and 8 chunks, 8 interleaved rounds, load 2.4) and ``_MEMOS`` (a memo may grow without a fork).
Tried and left out: this process validating a share beside ``workers - 1`` workers (big chunks
at both ends, the middle ones to whoever is free first, ``Future.cancel``). Interleaved with the
old dispatch in this script (``--quick --repeat 3``), it was worse in all three runs: CPU 2.80
against 2.55 (load 3.2), 2.80 against 2.70 (load 4.0) and 2.60 against 2.45 (load 1.8); wall
ratio 5.91 against 5.00, 9.05 against 7.65 and 5.64 against 5.07. Runs of the two alone (8-12
rounds) gave it 2.30 against 2.50, 2.50 against 2.70 and 2.45 against 2.45. No figure showed a
gain beyond the noise. The goal's baseline (:func:`stepping_time`) makes a batch per record
length in its timed run (94 lengths). The rollouts alone take 0.53-0.84 ms per record against
its 0.88-1.34, and against them the CPU ratio of 2 workers is 2.9-4.6. The pass in one run
(``--quick --repeat 3``, load 1.7), 2 workers, :func:`before_pool_pass` ("before 2-worker") /
now / kept pool: 743 / 797 / 830 validations/s, CPU 2.55 / 2.35 / 2.35 ms per validation
(1 worker: 2.10), goal-1 wall ratio 2.92 / 2.72 / 2.61, CPU ratio 2.76 / 2.55 / 2.55 (MuJoCo's
stepping 0.92 ms per record, the rollouts alone 0.56).

Issue 12's caller-as-worker pass (measured first, in one process; 200 chains, 2-core machine,
load 1.1-4 from other sessions). At load 1.1, 1 worker took 2.15 CPU ms per validation and 2 (the
default pool) 2.65. Per call, what the 0.5 ms per validation was: each worker unpickling its
models (0.2 ms each: the ``MjModel`` wrapper's construction, which ``copy.copy`` costs as well:
40 ms for 200), the executor's ``ForkingPickler`` pickling the results (20 ms per 100, where the C
``pickle.dumps`` takes 12 with protocol 4 and 9 with protocol 5; 4.7 KB and 19 small arrays
each), this process unpickling them (13 ms per 200), 4 chunks where 2 do (a chunk costs about 8
ms of its own: 4 and 8 chunks of 200 cost 0.1 and 0.3 ms per validation more than 1 or 2, 9
interleaved rounds), ``_code_state`` and its comparison (4.4 + 1.5 ms a call), and the two
processes slowing each other (this process's chunk of 100: 211 ms median beside the worker, 196
alone; the garbage collector is 1 % of a chunk). What changed (``experiment._dispatch``):
``validate_many(workers=n)`` cuts the models into n equal chunks, n - 1 forked workers take the
first ones and this process validates the last meanwhile, so half the models and results are
never pickled; the workers pickle their results themselves with the C pickler
(``_validate_chunk_pickled``, protocol 5); ``_code_state`` opens each value once (every module's
``__builtins__``, one dict, was 13k of its 24k objects): 4.4 + 1.5 -> 3.7 + 0.7 ms a call.
``ValidationPool(workers=n)`` now means n processes in all, n - 1 forked (its ``pids``).
:func:`before_caller_pass` ("before caller") is the dispatch it replaces (2 forked workers, 2
chunks each, this process waiting); its ``stealing`` ("now, stealing") is the alternative measured
and left out: 40 / 10 / 10 / 40 % chunks, the middle ones to whichever process is free first
(the worker's next submitted by its last one's done-callback: ``ProcessPoolExecutor`` hands a
worker its queued chunks at once, so ``Future.cancel`` cannot take them back). Its two extra
chunks cost more than its balance gave (CPU 2.50, 2.70, 2.70 and 2.55 ms per validation against
the fixed split's 2.50, 2.25, 2.50 and 2.25 in the four runs below; wall time no better). Also left out: a leaner ``Validation`` pickle (its 19 small arrays are
most of the 90 us; the only one rebuilt exactly, ``Response.t = arange(n) dt``, would save about
5 us) and a layout's models sent as one model plus the fields that differ (the worker needs a
model object per model, and that wrapper is what the unpickling costs), and a larger chunk for
this process (a worker's CPU per call was 1.035 of this process's, means of 25 calls of 200 on a
kept pool at load 4.9: at most about 2 % of the wall time to win). Four runs of
``--quick --repeat 5`` at load 4.9, 3.5, 4.8 and 4.5 (other sessions' benchmarks and tests on the
cores), CPU ms per validation, 1 worker / 2 workers "before caller" / now (the default pool) /
now on a kept pool / "now, stealing": 2.15 / 2.70 / 2.50 / 2.55 / 2.50, 2.00 / 2.50 / 2.25 /
2.20 / 2.70, 2.15 / 2.90 / 2.50 / 2.50 / 2.70 and 2.35 / 2.65 / 2.25 / 2.20 / 2.55: 2 workers
cost 0.20-0.40 ms per validation less than with the dispatch replaced, in every run, and every
result equals the loop's. The goal-1 CPU ratio (all processes' CPU over MuJoCo's one-thread
stepping, measured in the same run at 1.32, 1.97, 1.24 and 1.37 ms per record: the load inflates
it) was 2.04 -> 1.89, 1.27 -> 1.14, 2.33 -> 2.01 and 1.94 -> 1.64; the wall
ratios at these loads say more of the other sessions than of this code.

Issue 12's one batch per layout (the profile that started it: cProfile of ``validate_many(workers=1)``
on the 200 chains gave 157 ms inside ``mujoco._batch.rollout`` in 7 batches, against ~108 ms for MuJoCo stepping
the same records unpadded, ``stepping_time(rollout_only=True)``). ``simulate_grouped`` made a new batch
per group of records whose lengths differ by at most 1.25x, each stepped as long as its longest record
and cut back: 22,227 steps for the records' 19,962 (11 % padding), and 7 new batches (``new_batch``,
``set_models``, ``reset``: 0.5-0.9 ms each). Now each data layout's records run in one batch
(``simulate_models`` and ``simulate_many`` take a list of inputs of their own lengths): one
``Batch.rollout(ids=...)`` call per group of similar lengths, each simulation stepped once, from rest,
to its group's longest length. The groups minimise a cost over the distinct lengths (a dynamic
programme, ``physics.simulate._length_groups``, 0.15 ms for 94 lengths) that prices a call at 6 steps
and each simulation's state row at 0.3 (measured on a kept batch of the chains: a step 4-5 us, a call
20-30 us with its Python, loading and saving a row 1-2 us): 41 calls, 20,107 steps (0.7 % padding).
Tried first and measured out: stages (every simulation to the shortest length, then those that go on
to the next, each continuing from the state its row kept; bit-identical too): 25 stages and 20,332
steps, but each stage reloads every simulation still running (1,570 row loads against 200). On a kept
batch of the 200 chains, CPU ms of the rollouts, medians of 30 interleaved rounds at load 2.8-3.1:
groups 144.4, stages 151.0, one stage per distinct length 161.0 on one thread; 118.6 / 123.4 / 138.3
on 2 threads. The pass (``--quick --rollout``, CPU ms, medians of 7-9 interleaved rounds, four runs at
load 2.5, 2.7, 2.9 and 2.9, 2-core machine; the same bits, tests/test_simulate_lengths.py; the sweep's
chunks in the last two runs only):

====================================  ===================  ===================
per call                              twin                 one batch
====================================  ===================  ===================
simulate_grouped, the 200 chains      142.8 144.2 148.3    124.3 124.7 126.9
                                      137.2                122.9
  of which Batch.rollout              114.8 116.0 118.3    105.2 106.1 107.4
                                      112.0                103.4
  rollout calls                       7                    41
validate_many(workers=1), per valid   1.81 2.03 1.92 1.73  1.76 1.84 1.91 1.64
the sweep's chunks (1,024 configs)    441.0 330.7          400.0 315.9
  of which Batch.rollout              360.4 265.4          330.4 254.8
====================================  ===================  ===================

The rollouts now take what MuJoCo's stepping of the unpadded records does (stepping_time's rollouts
alone 110-112 ms wall in the quieter runs). The sweep's chunks (bench_sweep.py's validate study, 64
records of 45-51 steps a chunk, the ``fields=`` path) were one padded batch each; now 5-6 calls each. A
whole sweep run (``run_study`` on 1 worker, 7 interleaved rounds) cannot show the 3-9 % of its
simulation this saves: whichever setting runs second in a round pays about 10 % more CPU in all.
(c) in separate runs of the tree before and after, at load 3.3 and 3.5: 1 worker "now" 2.05 -> 1.90
CPU ms per validation, 2 workers 2.65 -> 2.60 (these CPU figures are os.times' 10 ms ticks over 200
validations, 0.05 ms steps; the load moved them more than the pass).
Issue 12's Python pass outside MuJoCo (``--quick --python --repeat 12``, (g): CPU ms per
validation, 200 chains, :func:`before_python_pass` against the new path in one process,
interleaved, the order swapped each round, medians of 12 rounds, load 3.1 from other sessions,
2-core machine; analyses, designs and validations equal):

==============================  ==============  ==============
stage                           before          now
==============================  ==============  ==============
analyze_many                    0.269           0.239
design_many                     0.174           0.095
run_designs (simulation)        0.685           0.678
identified_many                 0.414           0.411
compare_many                    0.149           0.138
validation_of                   0.007           0.007
the six                         1.71            1.58
_validate_chunk, whole          1.71            1.55
==============================  ==============  ==============

The simulation and the verdict are unchanged code (their swing is the load's); two earlier runs
at load 2.9 gave the whole chunk 1.76 -> 1.62 and 1.78 -> 1.64. Measured alone (15 interleaved
rounds, load 3.6): ``analyze_many`` 0.312 -> 0.259, ``design_many`` 0.221 -> 0.107. In the same
session ``--quick --repeat 5`` (load 3.0) gave 1 worker 1.70 CPU ms per validation and 2 workers
2.15 (445/s on the default pool, 462/s on a kept one, the other sessions' jobs on the cores);
CPU / MuJoCo's one-thread stepping 2.36 (0.91 ms per record). The profile first (cProfile of ``_validate_chunk`` on the 200
chains, 627 ms under the profiler, 382k calls, about 1,900 Python calls per validation): the
design 85 ms (``_design`` 64, of which ``record_plan`` 16, ``record_steps`` 12 and
``_peak_per_unit`` 13: numpy on 3-element arrays and 0-d values), the analysis's ``_modal_of``
39 ms (``minimal``, then ``undecided``: ``S_roots`` 28 and ``undecided_roots`` 18 of it, per
model), the identification's first columns 16 ms (``responses_of_modal_form`` per record);
``integrator_name`` read ``model.opt`` (a new wrapper each time) at each of its comparisons.
What changed, each fast path beside its twin and tested against it bit for bit:

- ``design_many`` designs each model in Python floats (``_design_lean``: ``record_plan``,
  ``record_steps``, ``_peak_per_unit`` and the lift to the rounding floor, each operation
  numpy's in its order; numpy sums fewer than 8 terms left to right, as a Python loop from 0
  does): 0.16 -> 0.05 ms a model. ``_design`` answers what it leaves: every refusal (its
  words), a record capped by ``max_steps``, 8 DoFs or more, a value that is not finite
  (tests/test_design_many.py: every input kind, the lift and the force range).
- ``analyze_many`` solves a chunk's N(S) in stacks (``fill_S_roots_many``: ``S_roots_rows``
  with the rounding tests, the matrices' degree and leading coefficient; each memo the bits of
  ``S_roots`` alone) and tests their rounding at once (``undecided_by_roots_many``:
  ``decided_batched`` with bounds 1e-9 wider than ``undecided_roots``' clears a model, which
  keeps the clearing exact even were the stacked bounds a few ulp apart; a model it does not
  clear gets ``undecided_roots`` itself). Each model's ``S_roots()`` still runs in its turn,
  so its refusals and warnings are its own. The minimal form, roots and test: about 120 -> 33
  us a model (tests/test_modal_many.py, tests/test_linearize_many.py).
- ``identify_many``'s lean starts compute the first columns of the records of one input head
  and of lengths within 1.25 of each other in one stack (``_free_responses_many``:
  ``discrete._free_tail``'s steps elementwise, a running product per row): 26 -> 17 us a
  record (tests/test_identify_batch.py).
- ``compare_many`` puts a plain identified model's own N(S) in its batch without asking its
  minimal form first: the batch's row test is ``minimal()``'s rule for such a model, and a row
  it does not solve the model solves itself (about 10 us a record; tests/test_compare_lean.py).
- ``integrator_name`` reads ``model.opt`` once; ``ModalModel._reduced`` computes the modes'
  Markov shares only where a mode went.

``scripts/check_roots_many.py`` (6,000 adversarial draws: 2-4 masses, masses and springs spanning
up to 1e12, dense or point weights, a cross spring half the time; seeds 0-2) runs
``fill_S_roots_many`` and ``undecided_by_roots_many`` against each model's own ``S_roots()`` and
``undecided()``: 4,640 decided by their roots, 3,322 solved in stacks, 151 undecided, every
answer and memo the same.

What is left of these stages, per validation: the linearisation 0.16 ms (MuJoCo's forward pass
0.04; the stacked checks' 48 field reads of every model 0.03-0.05; each ``Linearization``, its
note and DoF names 0.02), the modal stage 0.08 (``from_matrices_many``, ``minimal()``, the
paper's views), the design's stacked geometry and linearity 0.04 (``physics/simulate.py``),
the comparison 0.15 (already Python floats: the pairing, the errors, the moves' stacked roots),
and the identifier's record-by-record fit, pruning and uncertainty (about 0.3 ms).

Issue 12's packed transfer (section (c)'s "plain xfer" twins and its last line, "a worker's chunk"):
the forked worker's chunk was the call's critical path, and it began by unpickling its 100 models
(0.13-0.17 ms each with freeing them at the end: the ``MjModel`` wrapper's construction). The chunk
now travels as each model's MJB bytes, one array per layout (``physics.transfer.pack``: 11 us a
model in the caller, against 14 for pickling one); the worker loads the first as the template, maps
once per layout which MJB bytes belong to which field (every byte of each expandable field and of
``MjStatistic`` flipped in a copy), reads the bytes in which the others differ (on the random chains:
masses, inertias, stiffnesses, the tendons' weights, and the derived ``*_invweight0``,
``body_subtreemass``, ``dof_M0``, ``actuator_acc0``, ``stat.meanmass``/``meaninertia``) as the
batch's per-simulation fields, and writes each model into a scratch model kept per layout
(``Batch.get_model``), then saves it again and compares its bytes with those it came as: a model
that differs anywhere is loaded from its bytes plainly (tests/test_transfer.py). Receipt 0.161 ->
0.043 and 0.170 -> 0.069 CPU ms a model in two runs of ``--quick --repeat 5`` (load 3.2 and 2.7,
other sessions' jobs; the whole chunk 175 -> 164 and 202 -> 173 ms, the same bits); the call, on
2 workers, 483 -> 555/s and 790 -> 867/s on the default pool (CPU 2.20 -> 1.90, 2.10 -> 1.90 ms a
validation), 560 -> 596/s and 979 -> 878/s on a kept pool (CPU 1.95 -> 1.80, 1.90 -> 1.95: at this
load the wall and the 0.05 ms CPU ticks swing more than the 0.05 ms a validation the transfer
saves); a third run after the map moved to the caller (load 2.5): receipt 0.159 -> 0.043, chunk
176 -> 165 ms, default pool 458 -> 577/s (CPU 2.20 -> 1.85), kept 574 -> 599/s (1.75 both). The
"plain xfer" default pool costs more CPU in this table than in the focused runs below; it is not
forked again between calls (its worker's pid stays across rounds: checked). A focused run (the two transfers on a kept pool each and on a default pool each, 15
interleaved rounds, order swapped each round, load 1.4): kept 948 -> 1,008/s (CPU 1.90 -> 1.70),
default 1,004 -> 1,032/s (1.75 -> 1.70), wall median 211 -> 198 and 199 -> 194 ms a call; again at
load 1.6: kept 1,072 -> 1,174/s, default 1,081 -> 1,113/s (CPU 1.70 -> 1.60 both), wall 187 -> 170
and 185 -> 180 ms. The caller maps a layout's fields once per process (about 10 ms, 437 fields), and
workers forked after it inherit the map (one forked before maps the layout once itself); each
worker keeps its scratch models (up to 64 MiB) per thread and layout.

The lead's last readings (issue 12's end of session, 2-core machine, no other jobs, load 1.9):
``goal1_alone`` times the shipped call (``validate_many(workers=2)`` on its default pool) interleaved
round by round with MuJoCo's one-thread stepping of the same records, nothing else between them, so
that both meet the same load; the table's goal-1 lines measure the baseline once before the settings,
and each call there follows another setting (a fresh pool's fork, a twin's patched modules). Two
runs: the table's default pool 1.98 and 2.02 (1,207 and 1,165/s), kept pool 1.85 and 1.90; alone
2.05 and 2.09 (1,083 and 1,129/s; 1.67-2.97 per round, 7 of 20 rounds <= 2). This process's share is
1.04 times a worker's (``experiment._CALLER_WEIGHT``): with equal chunks the worker finished 8.5 ms
after this process's own 145 ms chunk (then 4.4 ms to unpickle its results), about 3 models; whole
calls at 1.0 / 1.04 / 1.08 were within the noise (medians 162.6 / 162.7 / 160.7 ms, 20 interleaved
rounds, load 1.0).

Issue 12's pass on the critical path outside the chunks (the "before way back" row:
:func:`before_way_back_pass`). Profile first: a worker's 96 validations came back as 424 KB of
pickle, 1,824 arrays (19 a validation: the linearisation's 6, the analytic model's 4, the record's
3, the identification's 5, its order trial's 1) and about 1,060 dataclass objects; numpy's own
reduction makes unpickling call a Python function per array (``_frombuffer``, then ``reshape``).
``experiment._dumps`` pickles each read-only C-contiguous array as ``np.ndarray(shape, dtype,
bytes)``, a C call: pickle + unpickle 5.0 + 3.4 -> 3.1 + 2.4 CPU ms in a warm loop; in the call
(kept pools forked with each setting, 20 interleaved calls, load 2.0-2.1) the worker's pickle
6.3 -> 5.2 ms and this process's unpickle 4.2 -> 3.2 ms, each validation equal to the loop's field
by field, its arrays of the same dtype, strides and flags (tests/test_results_pickle.py). The
workers' collector: a forked worker inherits this process's ~65,000 tracked objects in its oldest
generation, and a full collection there (about one call in 11) took 31-57 ms; ``gc.freeze()`` in
the worker's initializer makes it 4-6 ms (over 40 calls: 170 -> 19 ms in 3 collections each). Its
youngest generation at 5,000 new containers instead of 700: 12 -> 1 collections in a chunk (2.6 ->
0.95 ms), the worker's chunk CPU 151.4 -> 150.3 ms median over 30 interleaved calls (load 1.4-2.3;
tests/test_worker_init.py). Both are the worker's own settings; this process's are left alone.
Whole calls at the loads of this pass (2-4, other sessions' jobs: 300-490 ms a call, two to three
times a quiet one's), 40 rounds of "now" and "before way back" interleaved (the order swapped each
round), the CPU of all processes read from ``/proc/*/task/*/schedstat`` (ns): 3.1 ms a call less
(paired median; 25 of 40 rounds less), means 328.8 -> 320.7 ms (the workers' full collections);
the wall's paired median 7.9 ms less, at that load no more than a sign.

Measured and left out: (1) this process waiting, asleep, until the worker has begun its chunk (a
shared slot the worker marks) before beginning its own, so that the executor's manager and feeder
threads get the interpreter's lock at once: with an empty payload the worker began 8.9 ms after the
submit with this thread busy and 0.5 ms with it idle, but in the call it began 2.4 ms after the
submit without the wait and 2.0 ms with it (the 626 KB of packed models are pickled and piped
either way), while this process began its own chunk 2 ms later: paired median +5 ms a call over
30 rounds. (2) The results unpickled by the executor's manager thread as they arrive (a reduction
that calls ``pickle.loads``): the lock serialises that with this process's chunk, so it stays on
the critical path (paired median -0.9 ms over 40 rounds, 22 lower: noise). (3) A 1 MiB pipe for
the executor's queues (``F_SETPIPE_SZ``; with (2)): 6.4 ms from the worker's end to its results
here either way. (4) The packed models as
the first one's bytes and the 309 bytes in which the others differ (626 -> 40 KB): the executor
pickles the 626 KB in 0.06 ms, and 1 MB comes back in 0.5 ms when this process is idle. The "post"
2 ms after the unpickle: the lease's exit, 0.6-0.9 ms (``_DefaultPools.lease`` starts a
``threading.Timer`` thread each call, and ``start()`` waits for the new thread to run: alone 0.16 ms
median, 4 ms at the 90th percentile at load 3.4), and 1.3-1.9 ms of freeing the 200
validations that ``goal1_alone``'s statement drops inside its timing (0.02 ms with them kept); both
left as they are (the lease is another pass's; the baseline's timing frees its batches too).
Noticed: this process's own full collections cost 35-47 ms one call in about 8 (its tracked objects
and the results kept), and each ``ModalModel`` that is its own minimal form holds itself in its
``_minimal_memo``, a reference cycle (96 per chunk of 96, 672 objects) only the cyclic collector frees.

Issue 12's second Python pass outside the identifier and MuJoCo (:func:`before_second_python_pass`, the
twins; (g)'s "before 2nd"). The profile first (cProfile of the chunk's stages on the 200 chains, then
each stage's parts timed without it, CPU us a validation, load 1-2.5 from other sessions): the batched
linearisation 145-175, of which the stacked checks' field reads 30-40 (``_clear``: 32 fields, each
``np.array`` of 200 fresh views), the batch's forward 40, and its last loop 30 (each ``Linearization``'s
six read-only copies, its DoF names a field read per DoF, 3 warnings contexts a model in
``analyze_many``); the comparison 120-130 a record, of which its moves built as lists of lists and
packed into arrays again 40 (``_std_moves``, ``_structure_moves``, ``_batched_roots``) and the structure
checks 15 (170k list appends in 10 calls); the design 80-100 (``_design_lean`` 30-40, ``_geometries``
13, ``linear_by_construction_many`` 7-16, the two reading the same structure fields); the simulation's
Python 60-100 beside MuJoCo's rollout (500-540): ``_response`` 19, ``_prepare`` 13 (``_constraint_free``
10: four numpy ``any`` a model), ``_check_ctrlrange`` 6. What changed, each beside its twin (a switch
the twin flips) and tested against it bit for bit (tests/test_python_rows.py): a linearisation's and a
stacked modal model's rows of read-only stacks stored as they are (``Linearization._trusted``,
``modal.ROWS_AS_IS``); one warnings log for each of ``analyze_many``'s loops (``_each_recorded``); the
comparison's moves made as stacked rows per number of modes and solved with the models' own rows
(``_moves_solved``), its structure codes from one list (``_structures_moved``), its modes' errors stacked
(``MODES_AT_ONCE``: the pairing, errors and limits per number of modes); the simulated models'
constraint test (``_constraint_free_many``) and the inputs' extremes (``_spans``: a zero extreme, whose
sign a reduction's order decides, from the row's own ``min``) for all models at once; the design's
structure test asked once for both stacked reads (``experiment.SHARED_ONCE``), its length scales one
stack; and, without a switch (each tested against the code it replaced), ``math.sqrt`` for the real
roots in ``classify_roots``, ``paper_views``' values as lists, ``paper_coefficients`` of floats without
its 0-d array, no contact search in a model without geoms or pairs. Paired medians (now less twin, in
one round) of 30 interleaved rounds, CPU ms per validation, load 3.2-3.5 (other sessions' jobs):
analyze_many -0.010 (0.210 -> 0.200), design_many -0.004 (0.084 -> 0.079), the simulation -0.014
(0.596 -> 0.585), compare_many -0.034 (0.119 -> 0.087), the identification (unchanged code: the noise)
-0.003; the five -0.067 (1.340 -> 1.273). An earlier run at load 2.9 (before the modes' errors were
stacked): -0.014, -0.007, -0.009, -0.022, +0.001. Alone, 40 rounds at load 3.6: ``analyze_many`` 0.202
-> 0.191, ``compare_many`` 0.122 -> 0.090. (g), 12 rounds at load 3.8: the whole chunk 1.377 -> 1.321,
the six stages 1.383 -> 1.341; every analysis, design and validation equal. ``--quick --repeat 5`` at load
3.7, before the modes' errors were stacked (other sessions' benchmarks: MuJoCo's stepping itself measured
1.83 ms a record, twice its quiet figure, so the wall ratios say little): every setting "== loop" yes; CPU
of all processes over MuJoCo's one-thread stepping 1.09 (default pool) and 1.04 (kept pool); 2-core machine
throughout. What is left of these stages is spread thin: the field reads of the stacked checks (about
0.2 us a field and model, ~80 reads a model over the stages), ``select`` and ``layout`` asked again by
each stage, each ``Response``'s checks and copies (records.py), ``minimal()``'s reduction per model, and
the comparison's zeros (their pairing, errors and undecided flags per record in Python floats, 20-25 us).

The lead's readings after issue 12's ninth pass (fit16's staged identifier, anl16's second Python pass,
back16's way back, the lease's glance and watcher thread; 2-core machine, no other jobs, load 0.9-1.7):
two runs of ``--quick --repeat 5``: the default pool 1.82 and 1.64 (1,297 and 1,418/s), kept pool 1.74 and
1.61, CPU of all processes over MuJoCo's one-thread stepping 1.51-1.66; ``goal1_alone`` in six runs (four
of them this function alone, 10 rounds each) 1.57-1.78, 54 of 60 rounds <= 2, per round 1.53-2.68. An
instrumented copy of ``_dispatch`` (before the pass) had shown where a round above 2 comes from: the same
chunk's CPU time varied by 30 % between calls in either process (133-217 ms for the worker's 96 models),
the host slowing one vCPU at a time; the lease's ``_code_state`` walk was 3.2 + 0.6 ms of the 6-10 ms
before the chunks (``_Glance`` now: 0.53 ms median, the whole lease in and out 0.54, the walk 3.4; load 0.5).
``goal1_fresh`` (added after the review found the default pool forked again after a chunk met a record
length not seen before: a new memo, ``fit._FLOOR2``, was not in ``_MEMOS``) gives each round 200 chains
never validated before, the workers kept across the rounds: 1.76 (1,409/s, 9 of 10 rounds <= 2, load 0.7).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import os
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from physzeros.physics.analysis import analyze_mjmodel
from physzeros.algebra.chain import ChainSpec
from physzeros.physics.build import to_xml
from physzeros.physics.mjcf import load_model, load_model_string
from physzeros.physics.signals import VALIDATION_PERIODS
from physzeros.validate import validate, validate_many, validate_mjmodel

MODELS = Path(__file__).resolve().parents[1] / "models"
#: The issue's noise-free RK4 targets: omega, residue (of the largest), zeros (relative).
TARGETS = (1e-9, 1e-8, 1e-8)
X_GRID = (0.02, 0.05, 0.1, 0.2, 0.3)
PERIODS = (2.0, 3.0)


@contextlib.contextmanager
def _patched(*changes):
    """Each ``(obj, name, value)`` set for the block, and each attribute put back as it was after it (the twins'
    settings below)."""
    saved = [(obj, name, getattr(obj, name)) for obj, name, _ in changes]
    for obj, name, value in changes:
        setattr(obj, name, value)
    try:
        yield
    finally:
        for obj, name, value in saved:
            setattr(obj, name, value)


def median_time(fn, repeat: int):
    """(median seconds of ``repeat`` calls after one warm-up, last result)."""
    out = fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def meets(v) -> bool:
    e = v.errors
    return v.agree and e.omega <= TARGETS[0] and e.residue <= TARGETS[1] and e.zeros <= TARGETS[2]


def shipped_models(repeat: int) -> None:
    print(f"(a) shipped models at their own timestep (RK4, pulse, the default {VALIDATION_PERIODS:g} periods)")
    print(f"{'model':36s} {'dt':>8s} {'steps':>6s} {'ms':>7s} {'omega':>9s} {'residue':>9s} {'zeros':>9s} agree")
    for path in sorted(MODELS.glob("*.xml")):
        t, v = median_time(lambda: validate(path), repeat)
        e = v.errors
        print(f"{path.name:36s} {v.response.dt:8.2g} {v.steps:6d} {t * 1e3:7.2f} {e.omega:9.2g} {e.residue:9.2g} "
              f"{e.zeros:9.2g} {'yes' if v.agree else 'NO'}")
    print()


def steps_vs_accuracy(repeat: int) -> tuple[float, float]:
    print("(b) steps against accuracy, shipped models at dt = x / omega_max (worst errors over the models)")
    models = [(p.name, load_model(p)) for p in sorted(MODELS.glob("*.xml"))]
    w_max = {name: float(analyze_mjmodel(m, name=name).modal.omegas.max()) for name, m in models}
    print(f"{'x=w*dt':>7s} {'periods':>7s} {'steps':>6s} {'omega':>9s} {'residue':>9s} {'zeros':>9s} "
          f"{'agree':>6s} {'meet':>5s} {'ms':>7s}")
    best = None
    for x in X_GRID:
        for periods in PERIODS:
            steps, errs, agree, ok, ms = [], [], 0, 0, []
            for name, m in models:
                dt = x / w_max[name]
                t, v = median_time(lambda: validate_mjmodel(m, name=name, timestep=dt, periods=periods), repeat)
                steps.append(v.steps)
                errs.append((v.errors.omega, v.errors.residue, v.errors.zeros))
                agree += v.agree
                ok += meets(v)
                ms.append(t * 1e3)
            worst = np.max(np.array(errs), axis=0)
            med = float(np.median(steps))
            print(f"{x:7.2f} {periods:7.0f} {med:6.0f} {worst[0]:9.2g} {worst[1]:9.2g} {worst[2]:9.2g} "
                  f"{agree:3d}/{len(models):<2d} {ok:2d}/{len(models):<2d} {np.median(ms):7.2f}")
            if ok == len(models) and (best is None or med < best[0]):
                best = (med, x, periods)
    if best is None:
        raise SystemExit("no setting meets the targets on every shipped model")
    print(f"fewest steps meeting the targets on every model: omega_max*dt = {best[1]:g}, "
          f"{best[2]:g} periods ({best[0]:.0f} steps, median)\n")
    return best[1], best[2]


def random_chains(n: int, seed: int = 0) -> list[mujoco.MjModel]:
    """Seeded 3-mass chains with generic masses, springs and weights (as tests/test_validate.py's)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        masses = tuple(rng.uniform(0.5, 5.0, 3).round(6))
        k12, k23 = rng.uniform(20.0, 400.0, 2).round(6)
        b = tuple(rng.normal(size=3).round(6))
        c = tuple(rng.normal(size=3).round(6))
        out.append(load_model_string(to_xml(ChainSpec(masses=masses, k12=k12, k23=k23, b=b, c=c, integrator="RK4"))))
    return out


def stepping_time(validations, repeat: int, *, rollout_only: bool = False, threads: int = 1) -> float:
    """Seconds inside MuJoCo's batch rollout alone, on one thread, for the same records.

    ``threads=2``: the same batches split in two halves of about equal steps, each
    stepped by a thread of its own at once (MuJoCo's rollout releases the GIL): the
    time MuJoCo takes for these records on the 2 cores themselves, rather than the
    one-thread time halved.

    One batch per record length (the models' own timesteps and inputs, the
    actuator being each chain's only one), each made in the timed run (the
    goal's baseline: a ``Batch`` and the ``MjData`` it makes at its first record
    cost about 0.9 ms each, 94 lengths for the 200 chains); ``rollout_only``: the
    batches made beforehand, the timed run the resets and rollouts alone.
    """
    by_length: dict[int, list] = {}
    for v, m in validations:
        by_length.setdefault(v.steps, []).append((v, m))
    batches = []
    for n, items in by_length.items():
        ms = []
        for v, m in items:
            m = copy.copy(m)
            m.opt.timestep = v.response.dt
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # as simulate() does: no constraints here
            ms.append(m)
        control = np.stack([v.response.u for v, _ in items])[:, :, None]
        batches.append((n, ms, control))

    def run():
        for n, ms, control in batches:
            b = mj_batch.Batch(ms[0], len(ms), 1)
            b.set_models(ms)
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            b.rollout(n, control, record=("sensordata",))

    made = []
    for n, ms, control in batches:
        b = mj_batch.Batch(ms[0], len(ms), 1)
        b.set_models(ms)
        made.append(b)

    def rollouts():
        for b, (n, ms, control) in zip(made, batches):
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            b.rollout(n, control, record=("sensordata",))

    if threads == 1:
        return median_time(rollouts if rollout_only else run, repeat)[0]
    import threading

    halves: list[list] = [[] for _ in range(threads)]
    load = [0] * threads
    for b in sorted(batches, key=lambda x: -x[0] * len(x[1])):  # the longest first, each to the lighter half
        i = int(np.argmin(load))
        halves[i].append(b)
        load[i] += b[0] * len(b[1])

    def share(part):
        for n, ms, control in part:
            b = mj_batch.Batch(ms[0], len(ms), 1)
            b.set_models(ms)
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            b.rollout(n, control, record=("sensordata",))

    def together():
        ts = [threading.Thread(target=share, args=(part,)) for part in halves]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    return median_time(together, repeat)[0]


def cpu_seconds() -> float:
    """CPU seconds of this process and of its waited-for children (the worker processes)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def process_cpu(*, me_too: bool = False) -> dict[int, float]:
    """CPU seconds (user + system) of each live descendant process (a kept pool's workers, not yet
    waited for), and of this process with ``me_too``, by pid."""
    import psutil

    me = psutil.Process()
    out = {}
    for p in [me, *me.children(recursive=True)] if me_too else me.children(recursive=True):
        try:
            t = p.cpu_times()
            out[p.pid] = t.user + t.system
        except psutil.Error:
            pass
    return out


@contextlib.contextmanager
def cpu_meter(out: list):
    """Appends the CPU seconds of this process and all its children (waited for or alive) spent in the block.

    A child alive at the start and waited for in the block (a kept pool closed in it) enters the waited-for
    children's time with its whole life: what it had spent before the block is taken off.
    """
    c0, live0 = cpu_seconds(), process_cpu()
    yield
    live1 = process_cpu()
    out.append(cpu_seconds() - c0 + sum(t - live0.get(pid, 0.0) for pid, t in live1.items())
               - sum(t for pid, t in live0.items() if pid not in live1))


@contextlib.contextmanager
def old_path(on: bool):
    """The validation as it was before the per-model reuse (the twin path), when ``on``.

    A fresh ``MjData`` for every linearisation (``reuse_data=False``'s), and the
    analytic model's minimal form recomputed wherever it is read (in the design,
    the paper's view and the comparison) instead of once per analysis. Set before
    the pool forks, so the workers run it too; the results are the same bits.
    """
    import physzeros.physics.linearize as lz
    from physzeros.physics.analysis import Analysis

    if not on:
        yield
        return
    scratch, cached = lz._scratch_data, Analysis.__dict__["minimal"]
    lz._scratch_data = lambda model: mujoco.MjData(model)
    Analysis.minimal = property(lambda self: self.modal.minimal())  # type: ignore[assignment]
    try:
        yield
    finally:
        lz._scratch_data, Analysis.minimal = scratch, cached


@contextlib.contextmanager
def before_reuse_pass(on: bool):
    """The pipeline outside the identifier as it was before issue 12's reuse pass, when ``on``: the twins.

    ``ModalModel.minimal()`` computed afresh at every call, always a new model
    (``ModalModel._minimal(reuse=False)``, no memo, nor of its reduction), each record's comparison on its own (``compare`` one by one, its
    perturbation moves solved one at a time by ``_roots_of``), the chains' paper
    views one by one (``paper_view``; the sweep's truths and slow rows). Set
    before a pool forks, so the workers run it too; the same bits (tested).
    """
    import functools

    import physzeros.studies.analytic as an
    import physzeros.studies.validation as sv
    import physzeros.validate.comparison as cmp
    import physzeros.validate.experiment as ex
    from physzeros.algebra.modal import OMEGA_RTOL, RESIDUE_RTOL, ModalModel
    from physzeros.errors import PhyszerosError

    if not on:
        yield
        return

    def minimal(self, *, residue_rtol=RESIDUE_RTOL, omega_rtol=OMEGA_RTOL):
        return self._minimal(residue_rtol, omega_rtol, reuse=False)

    def compare_loop(truths, identifications, *, papers, tolerances=cmp.Tolerances(), minimals=None):
        minimals = [None] * len(identifications) if minimals is None else minimals
        out = []
        for t, i, p, m in zip(truths, identifications, papers, minimals):
            try:
                out.append(cmp.compare(t, i, paper=p, tolerances=tolerances, minimal=m))
            except PhyszerosError as exc:
                out.append(exc)
        return out

    saved = (ModalModel.minimal, ModalModel._reduce, ex.compare_many, an.paper_columns, sv._chain_truths)
    ModalModel.minimal = minimal  # type: ignore[method-assign]
    ModalModel._reduce = ModalModel._reduced  # type: ignore[method-assign]
    ex.compare_many = compare_loop
    an.paper_columns = functools.partial(saved[3], batch=False)
    sv._chain_truths = functools.partial(saved[4], batch=False)
    try:
        yield
    finally:
        (ModalModel.minimal, ModalModel._reduce, ex.compare_many, an.paper_columns,  # type: ignore[method-assign]
         sv._chain_truths) = saved


@contextlib.contextmanager
def before_lean_compare(on: bool):
    """The analytic and comparison side as it was before issue 12's lean comparison pass, when ``on``: the twins.

    Each record compared by ``_compare`` (numpy reductions, ``linear_sum_assignment``
    for every pairing, Zero objects for every move's zeros, the identified N(S)
    solved on its own) instead of ``_compare_lean``; ``ModalModel.S_roots`` computed
    afresh at each call (``_S_roots``, no memo); ``Validation.y_fit`` computed for
    every record, as it was when it was a field; ``paper_view`` computing the special values
    of alpha_v twice (``special_values`` and ``predicted_structure``); every ``ModalModel`` of
    ``from_matrices`` and ``minimal()`` built by the checked constructor (not ``_trusted``); the
    roots' rounding bounds of one model on arrays (``_carried``) and the pair test of ``minimal()``
    in numpy (``_pair_delta``). Set before a pool forks, so the
    workers run it too; the same bits (tests/test_compare_lean.py).
    """
    import physzeros.algebra.modal as md
    import physzeros.algebra.paper as pp
    import physzeros.physics.analysis as an
    import physzeros.validate.comparison as cmp
    import physzeros.validate.experiment as ex
    from physzeros.algebra.modal import ModalModel
    from physzeros.errors import NotPaperSystemError

    if not on:
        yield
        return

    def compare_twin(truth, ident, paper, tol, minimal, solved_std, solved_structure, roots_i=None, zstd=None,
                     flip=None):
        return cmp._compare(truth, ident, paper, tol, minimal, solved_std, solved_structure)

    def s_roots(self, *, degree_rtol=None, origin_rtol=None):
        if self.structural_roots is not None and degree_rtol is None and origin_rtol is None:
            return self.structural_roots.copy()
        return self._S_roots(degree_rtol, origin_rtol)

    def eager(*args, **kwargs):
        v = real(*args, **kwargs)
        v.y_fit  # noqa: B018 (read: computed, as the field was)
        return v

    def view_twin(model, *, minimal=None):  # the special values computed twice, as before
        reason = pp._why_not(model, minimal)
        if reason is not None:
            raise NotPaperSystemError(reason)
        m = model.minimal() if minimal is None else minimal
        aR, au, av = (float(x) for x in m.residues)
        k, e = (au / aR) / (av / aR), float(m.omegas[1]) / float(m.omegas[2])
        return pp._view(aR, au / aR, av / aR, float(m.omegas[1]), float(m.omegas[2]), k, e, *pp.special_values(k, e),
                        pp.predicted_structure(k, e, av / aR))

    def checked(cls, omegas, residues, residue_scales=None, residue_errors=None, **extra):
        return cls(omegas, residues, residue_scales, residue_errors, **extra)

    def no_stds(roots, moves):  # each record's twin computes its own (zero standard errors, structure check)
        return [None] * len(roots)

    def bounds_twin(omegas, residues, residue_errors, S_roots):  # the arrays' path for one model too
        lam = np.asarray(omegas, dtype=float) ** 2
        al = np.asarray(residues, dtype=float)
        S = md._roots_array(S_roots)
        modes, solver = md._carried(lam, al, S, [md._modes_perturbation(lam, np.asarray(residue_errors, dtype=float)),
                                                 md._solver_perturbation(lam, al)])
        return md.ROUNDING_MULTIPLE * (modes + solver)

    def pair_twin(om, al, i, others, a_i):
        return md._pair_delta(np.array(om), np.array(al), i, others, a_i)

    saved = (cmp._compare_lean, cmp._zero_stds, cmp._structures_moved, ModalModel.S_roots, ex.validation_of,
             pp.paper_view, an.paper_view, ModalModel.__dict__["_trusted"])
    real = saved[4]
    (cmp._compare_lean, cmp._zero_stds, cmp._structures_moved, ModalModel.S_roots, ex.validation_of,  # type: ignore
     pp.paper_view, an.paper_view, ModalModel._trusted) = (compare_twin, no_stds, no_stds, s_roots, eager, view_twin,
                                                           view_twin, classmethod(checked))
    saved_md = (md.root_rounding_bounds, md._pair_delta_of)
    md.root_rounding_bounds, md._pair_delta_of = bounds_twin, pair_twin  # type: ignore[assignment]
    try:
        yield
    finally:
        (cmp._compare_lean, cmp._zero_stds, cmp._structures_moved, ModalModel.S_roots,  # type: ignore
         ex.validation_of, pp.paper_view, an.paper_view, ModalModel._trusted) = saved
        md.root_rounding_bounds, md._pair_delta_of = saved_md


def analytic_stages(n: int, x: float, periods: float, repeat: int) -> None:
    """(e) CPU ms per validation of the analytic and comparison stages, before and after the lean comparison
    pass (:func:`before_lean_compare`), interleaved round by round in this process; medians of the rounds."""
    import physzeros.algebra.paper as pp  # pp.paper_view, ex.validation_of: the setting's (before_lean_compare's)
    import physzeros.validate.experiment as ex
    from physzeros.algebra.modal import ModalModel
    from physzeros.validate.comparison import compare_many

    models = []
    for m in random_chains(n):
        m.opt.timestep = x / float(analyze_mjmodel(m, name="probe").modal.omegas.max())
        models.append(m)
    names = [f"chain{i}" for i in range(n)]
    vs = validate_many(models, names=names, periods=periods, workers=1)
    lins = [v.analysis.linearization for v in vs]
    print(f"(e) the analytic and comparison stages of (c)'s {n} chains, CPU ms per validation, 'before' = "
          "before_lean_compare (medians of the rounds, interleaved)")
    stages = ("from_matrices + minimal + undecided", "paper_view", "compare_many", "validation_of",
              "validate_many(workers=1), all")
    times: dict = {(k, s): [] for k in ("before", "now") for s in stages}
    outs: dict = {}
    for rnd in range(repeat + 1):
        for key in ("before", "now"):
            with before_lean_compare(key == "before"):
                got = []
                c0 = time.process_time()
                for lin in lins:
                    modal = ModalModel.from_matrices(lin.M, lin.K, lin.b, lin.c)
                    minimal = modal.minimal()
                    modal.undecided(minimal=minimal)
                    got.append((modal, minimal))
                c1 = time.process_time()
                papers = [pp.paper_view(m, minimal=mi) for m, mi in got]
                c2 = time.process_time()
                cs = compare_many([m for m, _ in got], [v.identification for v in vs], papers=papers,
                                  minimals=[mi for _, mi in got])
                c3 = time.process_time()
                out = [ex.validation_of(v.analysis, v.response, v.identification, comparison=c) for v, c in zip(vs, cs)]
                c4 = time.process_time()
                whole = validate_many(models, names=names, periods=periods, workers=1)
                c5 = time.process_time()
            outs[key] = (cs, out, whole)
            if rnd:
                for s, dt in zip(stages, (c1 - c0, c2 - c1, c3 - c2, c4 - c3, c5 - c4)):
                    times[(key, s)].append(dt / n * 1e3)
    same = (outs["before"][0] == outs["now"][0]
            and all(a.verdict == b.verdict and a.errors == b.errors for a, b in zip(outs["before"][2], outs["now"][2])))
    print(f"{'stage':38s} {'before':>8s} {'now':>8s}")
    for s in stages:
        b, w = (float(np.median(times[(k, s)])) for k in ("before", "now"))
        print(f"{s:38s} {b:8.3f} {w:8.3f}")
    four = [sum(float(np.median(times[(k, s)])) for s in stages[:4]) for k in ("before", "now")]
    print(f"{'the four stages':38s} {four[0]:8.3f} {four[1]:8.3f}   results equal: {'yes' if same else 'NO'} "
          f"(load {os.getloadavg()[0]:.2f})")
    # issue 12's goal 1 on 2 workers, each setting on a pool of its own kept across the calls (forked inside
    # its setting, so its workers run it), interleaved round by round
    from physzeros.validate import ValidationPool

    t_step = stepping_time(list(zip(vs, models)), repeat)
    walls: dict = {"before": [], "now": []}
    cpus: dict = {"before": [], "now": []}
    with ValidationPool(workers=2) as pool_before, ValidationPool(workers=2) as pool_now:
        for rnd in range(repeat + 1):
            for key, pool in (("before", pool_before), ("now", pool_now)):
                with before_lean_compare(key == "before"):
                    cpu: list[float] = []
                    with cpu_meter(cpu):
                        t0 = time.perf_counter()
                        got2 = validate_many(models, names=names, periods=periods, workers=2, pool=pool)
                        wall = time.perf_counter() - t0
                if rnd:
                    walls[key].append(wall)
                    cpus[key].append(cpu[0])
                same = same and all(a.verdict == b.verdict and a.errors == b.errors for a, b in zip(got2, vs))
    print(f"MuJoCo stepping alone: {t_step / n * 1e3:.2f} ms per validation on one thread")
    for key in ("before", "now"):
        t, c = float(np.median(walls[key])), float(np.median(cpus[key]))
        print(f"2 workers, kept pool, {key:6s}: {n / t:5.0f} validations/s, CPU {c / n * 1e3:.2f} ms per validation; "
              f"goal 1: time / MuJoCo stepping on 2 cores = {t / (t_step / 2):.2f}, CPU / MuJoCo one-thread = "
              f"{c / t_step:.2f} (target <= 2; load {os.getloadavg()[0]:.2f})")
    print(f"results equal to the loop's: {'yes' if same else 'NO'}")


@contextlib.contextmanager
def physics_twins(on: bool):
    """The physics side of a validation as it was before issue 12's batched physics pass, when ``on``: the twins.

    Each model linearised on its own (``analyze_mjmodel`` in a loop instead of
    ``analyze_many``'s one ``mujoco.batch`` pass per layout), each design on its
    own (``design`` in a loop: ``geometry`` and ``linear_by_construction`` per
    model instead of per layout), and each simulated model a ``copy.copy``
    (``simulate_models(reuse=False)``) instead of a scratch model. Set before a
    pool forks, so the workers run it too; the same bits (tested).
    """
    import functools

    import physzeros.physics.simulate as sm
    import physzeros.validate.experiment as ex

    if not on:
        yield
        return

    def analyze_loop(mjmodels, *, names, keep_undecided=False):
        return [analyze_mjmodel(m, name=n, keep_undecided=keep_undecided) for m, n in zip(mjmodels, names)]

    def design_loop(mjmodels, analyses, dts, *, input_kind, periods):
        return [ex.design(m, a, dt, input_kind=input_kind, periods=periods)
                for m, a, dt in zip(mjmodels, analyses, dts)]

    saved = (ex.analyze_many, ex.design_many, ex.simulate_models)
    ex.analyze_many, ex.design_many = analyze_loop, design_loop
    ex.simulate_models = functools.partial(sm.simulate_models, reuse=False)
    try:
        yield
    finally:
        ex.analyze_many, ex.design_many, ex.simulate_models = saved


_BEFORE_POOL_PASS: dict = {}


@contextlib.contextmanager
def before_pool_pass(on: bool):
    """``validate_many`` as it was before issue 12's pass on the cost of 2 workers, when ``on``: the twins.

    Every package batch makes its own ``MjData`` template (``new_batch(template=False)``), and no memo
    may grow without forking the default pool again (``_MEMOS`` empty: the state holds each memo's
    entries, as before). The call runs on a default pool of its own (another ``_DefaultPools``), so that
    switching settings forks neither; the objects set are made once, so that the rounds see one state.
    The same bits (tests/test_batch_template.py).
    """
    import functools

    import physzeros.physics.linearize as lz
    import physzeros.physics.mjcf as mjcf
    import physzeros.physics.simulate as sm
    import physzeros.validate.experiment as ex

    if not on:
        yield
        return
    if not _BEFORE_POOL_PASS:
        _BEFORE_POOL_PASS.update(batch=functools.partial(mjcf.new_batch, template=False), memos={},
                                 pools=ex._DefaultPools())
    saved = (sm.new_batch, lz.new_batch, ex._MEMOS, ex._DEFAULT)
    sm.new_batch = lz.new_batch = _BEFORE_POOL_PASS["batch"]
    ex._MEMOS, ex._DEFAULT = _BEFORE_POOL_PASS["memos"], _BEFORE_POOL_PASS["pools"]
    try:
        yield
    finally:
        sm.new_batch, lz.new_batch, ex._MEMOS, ex._DEFAULT = saved


_BEFORE_CALLER_PASS: dict = {}


@contextlib.contextmanager
def before_caller_pass(on: bool, *, stealing: bool = False):
    """``validate_many(workers=n)``'s dispatch before issue 12's caller-as-worker pass, when ``on``: ``n``
    forked workers, :data:`~physzeros.validate.experiment._CHUNKS_PER_WORKER` chunks each, this process
    waiting, the results pickled by the executor (``_validate_chunk``, not ``_validate_chunk_pickled``).

    ``stealing``: instead, the alternative the pass measured and left out: this process and ``n - 1``
    workers, the models cut 40 / 10 / 10 / 40 %, a worker's chunk at the front and this process's at the
    back, each middle chunk to whichever is free first (a worker's next chunk is submitted by its last
    one's done-callback; this process claims from the back). The same bits either way.

    Each runs on a default pool of its own (another ``_DefaultPools``, whose pools fork ``n`` workers for
    the twin), so that switching settings forks neither; the objects set are made once.
    """
    import pickle
    import threading

    import physzeros.validate.experiment as ex

    if not on:
        yield
        return
    if not _BEFORE_CALLER_PASS:
        class _AllForked(ex._DefaultPools):  # a pool of n forked workers for n (ValidationPool(workers=n + 1))
            def lease(self, workers):
                return super().lease(workers + 1)

        def dispatch(mjmodels, names, pool, processes, job, *, here):
            bounds = np.linspace(0, len(mjmodels), min(ex._CHUNKS_PER_WORKER * processes, len(mjmodels)) + 1)
            chunks = [slice(int(lo), int(hi)) for lo, hi in zip(bounds[:-1].round(), bounds[1:].round())]
            executor = pool._executor()
            futures = [executor.submit(ex._validate_chunk, mjmodels[c], names[c], nthread=1, **job) for c in chunks]
            try:
                return [f.result() for f in futures]
            except BaseException:
                if not all(f.done() for f in futures):
                    pool._abandon()
                raise

        def stealing_dispatch(mjmodels, names, pool, processes, job, *, here):
            n = len(mjmodels)
            if not here or processes != 2 or n < 10:
                return _BEFORE_CALLER_PASS["shipped"](mjmodels, names, pool, processes, job, here=here)
            cuts = [0, round(0.4 * n), n // 2, round(0.6 * n), n]
            chunks = [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:])]
            executor = pool._executor()
            lock = threading.Lock()
            middle = [1, 2]  # unclaimed: the worker takes from the front, this process from the back
            futures: dict = {}

            def submit(k):
                futures[k] = executor.submit(ex._validate_chunk_pickled, mjmodels[chunks[k]], names[chunks[k]],
                                             nthread=1, **job)
                futures[k].add_done_callback(next_for_worker)

            def next_for_worker(_done):
                with lock:
                    if middle:
                        submit(middle.pop(0))

            with lock:
                submit(0)
            mine = {3: ex._validate_chunk(mjmodels[chunks[3]], names[chunks[3]], nthread=1, **job)}
            while True:
                with lock:
                    k = middle.pop() if middle else None
                if k is None:
                    break
                mine[k] = ex._validate_chunk(mjmodels[chunks[k]], names[chunks[k]], nthread=1, **job)
            with lock:
                held = dict(futures)
            return [mine[k] if k in mine else pickle.loads(held[k].result()) for k in range(4)]

        _BEFORE_CALLER_PASS.update(shipped=ex._dispatch, twin=(dispatch, _AllForked()),
                                   stealing=(stealing_dispatch, ex._DefaultPools()))
    dispatch, pools = _BEFORE_CALLER_PASS["stealing" if stealing else "twin"]
    with _patched((ex, "_dispatch", dispatch), (ex, "_DEFAULT", pools)):
        yield


_PLAIN_TRANSFER: dict = {}


@contextlib.contextmanager
def plain_transfer(on: bool):
    """A worker's chunk sent as its models pickled one by one, as before the packed transfer, when ``on``:
    the twin (``experiment._PACKED`` False). The call runs on a default pool of its own (another
    ``_DefaultPools``), so that switching settings forks neither. The same bits (tests/test_transfer.py)."""
    import physzeros.validate.experiment as ex

    if not on:
        yield
        return
    if not _PLAIN_TRANSFER:
        _PLAIN_TRANSFER.update(pools=ex._DefaultPools())
    with _patched((ex, "_PACKED", False), (ex, "_DEFAULT", _PLAIN_TRANSFER["pools"])):
        yield


_BEFORE_WAY_BACK: dict = {}


@contextlib.contextmanager
def before_way_back_pass(on: bool):
    """The way back and the workers' collector as before issue 12's pass on the critical path outside the
    chunks, when ``on``: each worker's validations pickled by plain ``pickle.dumps`` (``experiment._LEAN_RESULTS``
    False: numpy's reduction, a Python function per array on unpickling), its inherited objects not frozen
    (``_FREEZE_INHERITED`` False) and its youngest generation at Python's 700 (``_WORKER_GEN0`` None). The
    call runs on a default pool of its own, forked with these settings, so that switching forks neither.
    The same bits (tests/test_results_pickle.py, tests/test_worker_init.py)."""
    import physzeros.validate.experiment as ex

    if not on:
        yield
        return
    if not _BEFORE_WAY_BACK:
        _BEFORE_WAY_BACK.update(pools=ex._DefaultPools())
    with _patched((ex, "_LEAN_RESULTS", False), (ex, "_FREEZE_INHERITED", False), (ex, "_WORKER_GEN0", None),
                  (ex, "_DEFAULT", _BEFORE_WAY_BACK["pools"])):
        yield


def worker_receipt(models, names, periods: float, repeat: int) -> None:
    """A worker's side of a chunk of half the models, in this process: the receipt (unpickling the models and
    freeing them, against unpickling the packed bytes and rebuilding them into the scratch models:
    physics.transfer) and the whole chunk (receipt, validation, the results pickled, the models freed), the
    two transfers interleaved round by round, the order swapped each round; CPU ms, medians of
    ``2 repeat + 1`` rounds."""
    import pickle

    import physzeros.validate.experiment as ex
    from physzeros.physics.transfer import pack, unpack
    from physzeros.validate.comparison import Tolerances

    half = len(models) // 2
    chunk, chunk_names = models[:half], names[:half]
    job = dict(input_kind=ex.DEFAULT_INPUT, periods=periods, timestep=None, tolerances=Tolerances(), batch=True,
               nthread=1)
    sent = {"pickled": pickle.dumps(chunk, protocol=4), "packed": pickle.dumps(pack(chunk), protocol=4)}
    receive = {"pickled": pickle.loads, "packed": lambda b: unpack(pickle.loads(b))[0]}
    times: dict = {(k, part): [] for k in sent for part in ("receipt", "chunk")}
    repeat = 2 * repeat + 1
    for rnd in range(repeat + 1):
        for k in (("pickled", "packed") if rnd % 2 else ("packed", "pickled")):
            t0 = time.process_time()  # the receipt: the models received and, at the chunk's end, freed
            ms = receive[k](sent[k])
            del ms
            t1 = time.process_time()
            ms = receive[k](sent[k])  # the whole chunk, as the worker's task runs it
            ex._validate_chunk_pickled(ms, chunk_names, **job)
            del ms
            t2 = time.process_time()
            if rnd:
                times[(k, "receipt")].append(t1 - t0)
                times[(k, "chunk")].append(t2 - t1)
    med = {key: float(np.median(v)) for key, v in times.items()}
    print(f"a worker's chunk of {half} models, in this process (CPU ms, medians of {repeat}; load "
          f"{os.getloadavg()[0]:.2f}): receipt pickled {med[('pickled', 'receipt')] * 1e3:.2f} "
          f"({med[('pickled', 'receipt')] / half * 1e3:.3f} per model), packed {med[('packed', 'receipt')] * 1e3:.2f} "
          f"({med[('packed', 'receipt')] / half * 1e3:.3f} per model); whole chunk pickled "
          f"{med[('pickled', 'chunk')] * 1e3:.1f}, packed {med[('packed', 'chunk')] * 1e3:.1f} "
          f"({(med[('pickled', 'chunk')] - med[('packed', 'chunk')]) / half * 1e3:+.3f} ms per model saved)")


def throughput(n: int, x: float, periods: float, repeat: int) -> None:
    from physzeros.validate import ValidationPool

    models = []
    for m in random_chains(n):
        m.opt.timestep = x / float(analyze_mjmodel(m, name="probe").modal.omegas.max())  # (b)'s setting, per chain
        models.append(m)
    names = [f"chain{i}" for i in range(n)]
    print(f"(c) validate_many on {n} random 3-mass chains, each at dt = {x:g} / its omega_max, {periods:g} periods, "
          f"{os.cpu_count()} CPUs")
    t_loop, loop = median_time(lambda: [validate_mjmodel(m, name=nm, periods=periods) for m, nm in zip(models, names)],
                               repeat)
    steps = np.array([v.steps for v in loop])
    t_step = stepping_time(list(zip(loop, models)), repeat)
    t_roll = stepping_time(list(zip(loop, models)), repeat, rollout_only=True)
    t_two = stepping_time(list(zip(loop, models)), repeat, threads=2)
    print(f"steps per validation: median {np.median(steps):.0f} (range {steps.min()}..{steps.max()}); "
          f"worst errors omega {max(v.errors.omega for v in loop):.2g}, residue {max(v.errors.residue for v in loop):.2g}, "
          f"zeros {max(v.errors.zeros for v in loop):.2g}")
    print(f"baseline, a loop of validate_mjmodel: {n / t_loop:.0f} validations/s ({t_loop / n * 1e3:.2f} ms each); "
          f"MuJoCo stepping alone: {t_step * 1e3:.1f} ms on one thread ({t_step / n * 1e3:.2f} ms per validation; "
          f"the rollouts alone, their batches made beforehand: {t_roll / n * 1e3:.2f} ms); on 2 threads at once: "
          f"{t_two * 1e3:.1f} ms ({t_step / t_two:.2f}x one thread)")
    print("settings: 'before' = the pipeline before issue 12's reuse pass (before_reuse_pass: no minimal-form memo, "
          "compare one by one), 'physics twins' = as shipped but for the physics side before the batched physics "
          "pass (physics_twins: linearisation, design and model copies one model at a time), 'now' = as shipped "
          "(on 2 workers: validate_many's default pool, kept across the calls while the code is unchanged); "
          "'fresh pool' = a ValidationPool forked for each call (as 'before' and 'physics twins' on 2 workers); "
          "'kept pool' = one ValidationPool kept across the calls; 'before 2-worker' = the default pool before "
          "issue 12's pass on the cost of 2 workers (before_pool_pass: a fresh MjData template per batch, a pool "
          "forked again when a memo grew); 'before caller' = the dispatch before issue 12's caller-as-worker pass "
          "(before_caller_pass: 2 forked workers, 2 chunks each, this process waiting); 'now, stealing' = the "
          "alternative that pass left out (this process and 1 worker, the middle chunks to whichever is free first); "
          "every other 2-worker setting: this process and 1 forked worker, one chunk each; 'before', 'physics twins' "
          "and 'before 2-worker' also simulate in a new batch per group of similar lengths, padded "
          "(before_one_batch_pass); all with the chunk's records identified in one batch; 'plain xfer' and "
          "'plain xfer, kept' = 'now' and 'now, kept pool' with the worker's chunk sent as its models pickled one "
          "by one (plain_transfer: the twin of the packed transfer, physics.transfer); 'before way back' = 'now' with "
          "the workers' results pickled plainly and their collector as Python sets it (before_way_back_pass)")
    print(f"{'workers':>7s} {'setting':>16s} {'valid/s':>8s} {'ms/valid':>8s} {'in MuJoCo':>9s} {'agree':>8s} "
          f"{'vs loop':>8s} {'== loop':>8s} {'CPU ms':>8s} {'load':>5s}")
    # the settings interleaved, one call each per round (the first round a warm-up, not counted, which also forks
    # the kept pool), so that the other processes' load falls on all of them alike; medians over the rounds
    settings = ((1, "before"), (1, "physics twins"), (1, "now"), (2, "before"), (2, "physics twins"),
                (2, "now, fresh pool"), (2, "before 2-worker"), (2, "before caller"), (2, "now, stealing"),
                (2, "now"), (2, "now, kept pool"), (2, "plain xfer"), (2, "plain xfer, kept"), (2, "before way back"))
    walls: dict = {k: [] for k in settings}
    cpus: dict = {k: [] for k in settings}
    outs: dict = {}
    with ValidationPool(workers=2) as kept, ValidationPool(workers=2) as kept_plain:
        for rnd in range(repeat + 1):
            for key in settings:
                workers, setting = key
                with before_reuse_pass(setting == "before"), physics_twins(setting in ("before", "physics twins")), \
                        before_pool_pass(setting == "before 2-worker"), \
                        before_caller_pass(setting in ("before caller", "now, stealing"),
                                           stealing=setting == "now, stealing"), \
                        before_one_batch_pass(setting in ("before", "physics twins", "before 2-worker")), \
                        plain_transfer(setting.startswith("plain xfer")), \
                        before_way_back_pass(setting == "before way back"):
                    cpu: list[float] = []
                    with cpu_meter(cpu):
                        t0 = time.perf_counter()
                        with contextlib.ExitStack() as stack:
                            pool = (kept_plain if setting == "plain xfer, kept" else kept if "kept" in setting
                                    else None if setting in ("now", "before 2-worker", "before caller",
                                                             "now, stealing", "plain xfer", "before way back")
                                    else stack.enter_context(ValidationPool(workers=workers)))
                            outs[key] = validate_many(models, names=names, periods=periods, workers=workers,
                                                      pool=pool if workers > 1 else None)
                        wall = time.perf_counter() - t0
                    if rnd:
                        walls[key].append(wall)
                        cpus[key].append(cpu[0])  # this process and its workers
    for key in settings:
        workers, setting = key
        t, cpu, out = float(np.median(walls[key])), float(np.median(cpus[key])), outs[key]
        same = all(a.errors == b.errors and a.verdict == b.verdict and np.array_equal(a.identified.omegas, b.identified.omegas)
                   and np.array_equal(a.identified.residues, b.identified.residues)
                   and np.array_equal(a.response.y, b.response.y) for a, b in zip(out, loop))
        agree = sum(v.agree for v in out)
        share = t_step / (t * workers)  # of the core-time the workers had
        print(f"{workers:7d} {setting:>16s} {n / t:8.0f} {t / n * 1e3:8.2f} {share:9.1%} {agree:4d}/{n:<3d} "
              f"{t_loop / t:7.2f}x {'yes' if same else 'NO':>8s} {cpu / n * 1e3:8.2f} {os.getloadavg()[0]:5.2f}")
    for key in settings:
        workers, setting = key
        if workers != 2:
            continue
        t, cpu = float(np.median(walls[key])), float(np.median(cpus[key]))
        # issue 12, goal 1: no more than 2x the time MuJoCo needs to step the same records on the same
        # cores (its one-thread time over the 2 workers)
        ratio = t / (t_step / workers)
        print(f"issue 12 goal 1 ({setting}): time / MuJoCo stepping on {workers} cores = {ratio:.2f} (target <= 2: "
              f"{'met' if ratio <= 2 else 'NOT met'}; {n / t:.0f}/s measured, {2 * n / cpu:.0f}/s if both cores "
              f"were ours: 2 / CPU time per validation); CPU time of all processes / MuJoCo's one-thread "
              f"stepping time (less sensitive to the load) = {cpu / t_step:.2f} (load {os.getloadavg()[0]:.2f}); "
              f"against the rollouts alone: time {t / (t_roll / workers):.2f}, CPU {cpu / t_roll:.2f}; against "
              f"MuJoCo's stepping measured on 2 threads at once: time {t / t_two:.2f}")
    goal1_alone(models, names, periods, repeat)
    goal1_fresh(n, x, periods, repeat)
    worker_receipt(models, names, periods, repeat)


def _goal1_rounds(models_of, names, periods: float, repeat: int) -> tuple[str, set]:
    """``2 * repeat`` rounds after a warm-up round, each the shipped call (``validate_many(workers=2)``, its
    default pool) on ``models_of(round)`` and then MuJoCo's one-thread stepping of its records
    (:func:`stepping_time`), nothing else between them, so that both meet the same load: (the figures'
    words, medians and each round's own ratio; the default pool's worker ids seen after the rounds)."""
    from physzeros.validate import experiment

    walls, steps, pids = [], [], set()
    for rnd in range(2 * repeat + 1):
        models = models_of(rnd)
        t0 = time.perf_counter()
        out = validate_many(models, names=names, periods=periods, workers=2)
        wall = time.perf_counter() - t0
        step = stepping_time(list(zip(out, models)), 1)
        if rnd:
            walls.append(wall)
            steps.append(step)
            pids.add(experiment._DEFAULT.pids)
    n = len(names)
    t, s = float(np.median(walls)), float(np.median(steps))
    ratio = t / (s / 2)
    rounds = sorted(w / (st / 2) for w, st in zip(walls, steps))
    return (f"{n / t:.0f}/s, MuJoCo {s / n * 1e3:.2f} ms per record; time / MuJoCo stepping on 2 cores = "
            f"{ratio:.2f} (target <= 2: {'met' if ratio <= 2 else 'NOT met'}); per round {rounds[0]:.2f}.."
            f"{rounds[-1]:.2f}, {sum(r <= 2 for r in rounds)} of {len(rounds)} rounds <= 2"), pids


def goal1_alone(models, names, periods: float, repeat: int) -> None:
    """Issue 12's goal 1 for the shipped call alone, interleaved round by round with MuJoCo's one-thread
    stepping of the same records (:func:`_goal1_rounds`; in the table above, the baseline is measured once
    before the settings, and each call follows another setting: a fresh pool's fork, a twin's patched
    modules). The call's records are the loop's bit for bit (the table's "== loop")."""
    figures, _ = _goal1_rounds(lambda rnd: models, names, periods, repeat)
    print(f"issue 12 goal 1, the shipped call alone (validate_many(workers=2), its default pool, interleaved with "
          f"MuJoCo's one-thread stepping of the same records, medians of {2 * repeat} rounds): {figures} "
          f"(load {os.getloadavg()[0]:.2f})")


def goal1_fresh(n: int, x: float, periods: float, repeat: int) -> None:
    """Issue 12's goal 1 on models the call has not seen: each round a new seeded set of ``n`` random chains
    (seeds 1000, 1001, ...), as :func:`goal1_alone` otherwise; the default pool must serve every round with
    the workers it forked first (its code unchanged: the records' new lengths only grow its memos)."""

    def models_of(rnd):
        models = []
        for m in random_chains(n, seed=1000 + rnd):
            m.opt.timestep = x / float(analyze_mjmodel(m, name="probe").modal.omegas.max())
            models.append(m)
        return models

    figures, pids = _goal1_rounds(models_of, [f"chain{i}" for i in range(n)], periods, repeat)
    print(f"issue 12 goal 1 on new models each round ({2 * repeat} rounds of {n} chains never validated before): "
          f"{figures}; the default pool's workers "
          f"{'kept across the rounds' if len(pids) == 1 else f'forked {len(pids)} times'} "
          f"(load {os.getloadavg()[0]:.2f})")


def design_costs(n: int, x: float, periods: float, repeat: int) -> None:
    import sys
    import warnings

    from physzeros.physics.simulate import simulate
    from physzeros.validate.experiment import design, linear_record

    sys.path.insert(0, str(MODELS.parent / "tests"))
    import _verdict_models as vm  # the hand-written models of tests/test_verdicts.py

    print(f"(d) the experiment's design (load {os.getloadavg()[0]:.2f})")
    models = []
    for m in random_chains(n):
        m.opt.timestep = x / float(analyze_mjmodel(m, name="probe").modal.omegas.max())
        models.append(m)
    analyses = [analyze_mjmodel(m, name="c") for m in models]
    c0 = time.process_time()
    for _ in range(repeat):
        for m, a in zip(models, analyses):
            design(m, a, float(m.opt.timestep), periods=periods)
    t_design = (time.process_time() - c0) / (repeat * n)
    c0 = time.process_time()
    for m in models:
        validate_mjmodel(m, name="c", periods=periods)
    t_all = (time.process_time() - c0) / n
    print(f"design of the {n} chains: {t_design * 1e3:.3f} CPU ms per validation of {t_all * 1e3:.2f} "
          f"({t_design / t_all:.1%}); they are linear by construction: no superposition check")
    # the same validate_many with the design against a bare one (record length and a 1 N input only,
    # what validation did before issue 9), alternated in this process so that both see the same load
    import physzeros.validate.experiment as ex

    real = ex.design_many

    def bare(mjmodel, analysis, dt, *, input_kind="pulse", periods, seed=0, noisy=False, steps=None,
             amplitude=None, max_steps=ex.MAX_STEPS, integrator=None):
        om = analysis.modal.minimal().omegas
        k = ex.record_steps(om, dt, periods=periods, noisy=noisy, max_steps=max_steps)
        u = ex.make_input(input_kind, k, dt, omegas=om[om > 0], amplitude=1.0, rng=np.random.default_rng(seed))
        return ex.Design(u=u, amplitude=1.0, rule="bare", peak_fraction=0.0, linear_by_construction=True)

    def bare_many(mjmodels, analyses, dts, *, input_kind, periods):  # what validate_many's chunks call
        return [bare(m, a, dt, input_kind=input_kind, periods=periods) for m, a, dt in zip(mjmodels, analyses, dts)]

    names = [f"c{i}" for i in range(n)]
    res: dict[str, list[float]] = {"bare": [], "designed": []}
    try:
        for _ in range(max(3, repeat)):
            for key, f in (("bare", bare_many), ("designed", real)):
                ex.design_many = f
                c0 = time.process_time()
                validate_many(models, names=names, periods=periods, workers=1, nthread=1)
                res[key].append((time.process_time() - c0) / n * 1e3)
    finally:
        ex.design_many = real
    for key, v in res.items():
        print(f"validate_many, {key:8s} design: CPU ms per validation min {min(v):.3f}, median {np.median(v):.3f} "
              f"(load {os.getloadavg()[0]:.2f})")
    print(f"{'model':20s} {'steps':>7s} {'plain ms':>9s} {'checked ms':>10s} {'validate ms':>11s} {'amplitude N':>12s} "
          f"{'defect':>8s} verdict")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in ("pendulum", "string", "spatial_tendonpos", "spatial_actuatorpos", "stiff", "close", "weak",
                     "grounded10"):
            m = load_model_string(vm.MODELS[name])
            a = analyze_mjmodel(m, name=name)
            d = design(m, a, float(m.opt.timestep), periods=periods)
            t_plain, _ = median_time(lambda: simulate(m, d.u), repeat)
            t_checked, (r, amp, defect, _) = median_time(
                lambda: linear_record(m, d, True, actuator=None, sensor=None, integrator=None, timestep=None,
                                      input_kind="pulse"), repeat)
            t_v, v = median_time(lambda: validate_mjmodel(m, name=name, periods=periods), max(1, repeat // 2))
            dd = "-" if defect is None else f"{defect:.1e}"
            print(f"{name:20s} {v.steps:7d} {t_plain * 1e3:9.2f} {t_checked * 1e3:10.2f} {t_v * 1e3:11.1f} "
                  f"{amp:12.3g} {dd:>8s} {v.verdict}")


@contextlib.contextmanager
def before_one_batch_pass(on: bool):
    """``simulate_grouped`` as it was before issue 12's one-batch pass, when ``on``: its twin (``one_batch=False``).

    Batches of records whose lengths differ by at most 1.25x, each stepped as
    long as its longest record and cut back, a new batch each; the same bits
    (tests/test_simulate_lengths.py).
    """
    import functools

    import physzeros.validate.experiment as ex

    if not on:
        yield
        return
    saved = ex.simulate_grouped
    ex.simulate_grouped = functools.partial(saved, one_batch=False)
    try:
        yield
    finally:
        ex.simulate_grouped = saved


@contextlib.contextmanager
def rollout_meter(out: list):
    """Adds the seconds spent in ``mujoco.batch.Batch.rollout`` (this process's CPU, all its threads) and its calls to ``out``."""
    saved = mj_batch.Batch.rollout
    spent = [0.0, 0]

    def timed(self, *args, **kwargs):
        t0 = time.process_time()
        try:
            return saved(self, *args, **kwargs)
        finally:
            spent[0] += time.process_time() - t0
            spent[1] += 1

    mj_batch.Batch.rollout = timed
    try:
        yield
    finally:
        mj_batch.Batch.rollout = saved
        out.extend(spent)


def _sweep_simulations(n: int, chunk: int) -> list:
    """The ``simulate_grouped`` calls (args, kwargs) of bench_sweep.py's validate study of ``n`` configurations."""
    import math
    import tempfile

    from bench_sweep import VALIDATE

    from physzeros.studies import validation as sv
    from physzeros.studies.schema import load_study
    from physzeros.studies.sweep import LocalExecutor, run_study

    calls = []
    plain = sv.simulate_grouped

    def spy(*args, **kwargs):
        calls.append((args, kwargs))
        return plain(*args, **kwargs)

    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "validate.toml"
        m = max(1, int(round(math.sqrt(n))))
        f.write_text(VALIDATE.format(n1=m, n2=max(1, n // m), chunk=chunk))
        sv.simulate_grouped = spy
        try:
            with LocalExecutor(workers=1) as executor:  # in this process
                run_study(load_study(f), Path(tmp) / "out", executor=executor, overwrite=True)
        finally:
            sv.simulate_grouped = plain
    return calls


def one_batch_rollout(n: int, x: float, periods: float, repeat: int) -> None:
    """(f) issue 12's one-batch pass: simulate_grouped and validate_many(workers=1), the twin against as shipped."""
    import physzeros.validate.experiment as ex

    models = []
    for m in random_chains(n):
        m.opt.timestep = x / float(analyze_mjmodel(m, name="probe").modal.omegas.max())  # (c)'s setting
        models.append(m)
    names = [f"chain{i}" for i in range(n)]
    analyses = ex.analyze_many(models, names=names)
    designs = ex.design_many(models, analyses, [float(m.opt.timestep) for m in models], input_kind="pulse",
                             periods=periods)
    inputs = [d.u for d in designs]
    lengths = np.array([u.size for u in inputs])
    print(f"(f) issue 12's one batch per layout: {n} random 3-mass chains at dt = {x:g} / omega_max, {periods:g} periods "
          f"({lengths.sum()} steps in all, lengths {lengths.min()}..{lengths.max()}, {np.unique(lengths).size} "
          f"distinct); CPU ms, medians of {repeat} interleaved rounds after a warm-up round")
    t_roll = stepping_time([(validate_mjmodel(m, name=nm, periods=periods), m) for m, nm in zip(models, names)],
                           repeat, rollout_only=True)
    rows = {}
    for rnd in range(repeat + 1):
        for before in (True, False):
            with before_one_batch_pass(before):
                for what in ("simulate_grouped", "validate_many"):
                    meter: list = []
                    with rollout_meter(meter):
                        t0 = time.process_time()
                        if what == "simulate_grouped":
                            out = ex.simulate_grouped(models, inputs)
                        else:
                            out = validate_many(models, names=names, periods=periods, workers=1)
                        cpu = time.process_time() - t0
                    if rnd:
                        rows.setdefault((what, before), []).append((cpu, meter[0], meter[1]))
                    if what == "simulate_grouped":
                        ok = all(np.array_equal(r.y, ex.simulate(m, u).y) for r, m, u in list(zip(out, models, inputs))[:20])
                        assert ok, "a record differs from simulate"
    sweep_calls = _sweep_simulations(1024, 64)
    for rnd in range(repeat + 1):
        for before in (True, False):
            meter = []
            with rollout_meter(meter):
                t0 = time.process_time()
                for args, kwargs in sweep_calls:
                    ex.simulate_grouped(*args, **kwargs, one_batch=not before)
                cpu = time.process_time() - t0
            if rnd:
                rows.setdefault(("sweep's chunks", before), []).append((cpu, meter[0], meter[1]))
    print(f"MuJoCo stepping the same records, one batch per length made beforehand (stepping_time(rollout_only=True)): "
          f"{t_roll * 1e3:.1f} ms wall; \"sweep's chunks\": the simulate_grouped calls (fields=, one model) of "
          f"bench_sweep.py's validate study, 1,024 configurations in {len(sweep_calls)} chunks of 64, replayed")
    print(f"{'call':>18s} {'setting':>22s} {'CPU ms':>8s} {'rollout ms':>10s} {'calls':>6s} {'per record':>10s}")
    for (what, before), vals in rows.items():
        a = np.array(vals)
        cpu, roll, calls = np.median(a[:, 0]), np.median(a[:, 1]), int(a[0, 2])
        setting = "twin (padded groups)" if before else "one batch (shipped)"
        records = sum(len(args[1]) for args, _ in sweep_calls) if what == "sweep's chunks" else n
        print(f"{what:>18s} {setting:>22s} {cpu * 1e3:8.1f} {roll * 1e3:10.1f} {calls:6d} {cpu / records * 1e3:10.3f}")
    print(f"load {os.getloadavg()[0]:.2f}")


@contextlib.contextmanager
def before_python_pass(on: bool):
    """Issue 12's Python pass outside MuJoCo undone while on: the design per model in numpy
    (``_design_lean`` answers None, so ``design_many`` gives every model to ``_design``, its twin), each
    model's roots of N(S) and their rounding test on its own (``ModalModel.S_roots`` and ``undecided``, the
    twins of ``fill_S_roots_many`` and ``undecided_by_roots_many``), the lean starts' first columns record
    by record (``_free_responses_many`` answers None), each identified model's minimal form asked before
    the comparison's batch (``_plain``) and ``integrator_name`` reading ``model.opt`` at each comparison."""
    if not on:
        yield
        return
    import physzeros.physics.analysis as an
    import physzeros.physics.build as bd
    import physzeros.validate.experiment as ex

    import physzeros.identify.batch as ib
    import physzeros.validate.comparison as cm

    saved = (ex._design_lean, an.undecided_by_roots_many, bd.integrator_name, ib._free_responses_many,
             an.fill_S_roots_many, cm._plain)
    plain = cm._plain

    def integrator_name(model):
        return next((k for k, v in bd.MJ_INTEGRATORS.items() if v == model.opt.integrator), None)

    ex._design_lean = lambda *a, **k: None
    an.undecided_by_roots_many = lambda models, minimals: [m.undecided(minimal=mm) for m, mm in zip(models, minimals)]
    bd.integrator_name = integrator_name
    ib._free_responses_many = lambda forms, recs: [None] * len(forms)
    an.fill_S_roots_many = lambda models, minimals: []
    cm._plain = lambda model: plain(model) and model.minimal() is model  # its minimal form asked first
    try:
        yield
    finally:
        (ex._design_lean, an.undecided_by_roots_many, bd.integrator_name, ib._free_responses_many,
         an.fill_S_roots_many, cm._plain) = saved


@contextlib.contextmanager
def before_second_python_pass(on: bool):
    """Issue 12's second Python pass outside the identifier and MuJoCo undone while on: each linearisation's
    arrays copied by ``Linearization``'s constructor (``linearize.TRUSTED_ROWS``) and each stacked modal model's
    (``modal.ROWS_AS_IS``), a warnings log per model in
    ``analyze_many``'s loops (``analysis._each_recorded_apart``), the structure checks of the comparison grouped
    by degree record by record (``comparison._structures_moved_by_degree``), the comparison's moves as lists per
    record (``comparison._moves_solved_listed``) and its modes' errors record by record
    (``comparison.MODES_AT_ONCE``), each simulated model's constraint test on its own
    (``simulate.CONSTRAINT_FREE_MANY``), the design's two stacked reads each asking whether the models share
    their structure (``experiment.SHARED_ONCE``), and each input's extremes for its control-range check from
    its own ``min()`` and ``max()`` (``simulate.SPANS_AT_ONCE``)."""
    if not on:
        yield
        return
    import physzeros.physics.analysis as an
    import physzeros.physics.linearize as lz

    import physzeros.validate.comparison as cm

    import physzeros.physics.simulate as sm

    import physzeros.validate.experiment as ex

    import physzeros.algebra.modal as md

    with _patched((lz, "TRUSTED_ROWS", False), (an, "_each_recorded", an._each_recorded_apart),
                  (cm, "_structures_moved", cm._structures_moved_by_degree),
                  (cm, "_moves_solved", cm._moves_solved_listed), (sm, "CONSTRAINT_FREE_MANY", False),
                  (ex, "SHARED_ONCE", False), (sm, "SPANS_AT_ONCE", False), (md, "ROWS_AS_IS", False),
                  (cm, "MODES_AT_ONCE", False)):
        yield


def python_stages(n: int, x: float, periods: float, repeat: int) -> None:
    """(g) CPU ms per validation of each stage of ``validate_many(workers=1)``'s chunk (its own calls, in its
    order), before and after issue 12's Python pass outside MuJoCo (:func:`before_python_pass`),
    interleaved round by round in this process; medians of the rounds after a warm-up round."""
    import dataclasses as dc
    import gc
    import json
    import warnings

    import physzeros.validate.experiment as ex
    from physzeros.cores import one_blas_thread
    from physzeros.physics.analysis import analyze_many
    from physzeros.validate.comparison import Tolerances, compare_many

    models = []
    for m in random_chains(n):
        m.opt.timestep = x / float(analyze_mjmodel(m, name="probe").modal.omegas.max())
        models.append(m)
    names = [f"chain{i}" for i in range(n)]
    tol = Tolerances()
    stages = ("analyze_many", "design_many", "run_designs (simulation)", "identified_many", "compare_many",
              "validation_of", "the six", "_validate_chunk, whole")
    keys = ("before", "before 2nd", "now")
    times: dict = {(k, s): [] for k in keys for s in stages}
    outs: dict = {}
    pt = time.process_time
    print(f"(g) the stages of validate_many(workers=1)'s chunk on (c)'s {n} chains, CPU ms per validation, "
          "'before' = before_python_pass, 'before 2nd' = before_second_python_pass (medians of the rounds, "
          "interleaved, the order turned each round)")
    for rnd in range(repeat + 1):
        for key in keys[rnd % 3:] + keys[:rnd % 3]:
            gc.collect()  # each setting from the same collector's state
            with before_python_pass(key == "before"), before_second_python_pass(key == "before 2nd"), \
                    warnings.catch_warnings(record=True), one_blas_thread:
                warnings.simplefilter("always")  # as the chunk runs them (_validate_chunk)
                c0 = pt()
                an = analyze_many(models, names=names)
                c1 = pt()
                dts = [float(m.opt.timestep) for m in models]
                ds = ex.design_many(models, an, dts, input_kind="pulse", periods=periods)
                c2 = pt()
                runs = ex.run_designs(models, ds, timestep=None, nthread=1, input_kind="pulse")
                c3 = pt()
                ids = ex.identified_many([r[0] for r in runs], n_dofs=[a.linearization.n_dofs for a in an],
                                         unresolved_allowed=[False] * n)
                c4 = pt()
                cs = compare_many([a.modal for a in an], [i for i, _ in ids], papers=[a.paper for a in an],
                                  tolerances=tol, minimals=[a.minimal for a in an])
                c5 = pt()
                vs = [ex.validation_of(a, r, i, tolerances=tol, amplitude=amp, superposition=sd,
                                       limits=d.limits + lim, coordinates=d.coordinate_scale, comparison=c)
                      for a, (r, amp, sd, lim), (i, _), d, c in zip(an, runs, ids, ds, cs)]
                c6 = pt()
                whole, _ = ex._validate_chunk(models, names, input_kind="pulse", periods=periods, timestep=None,
                                              nthread=1, tolerances=tol)
                c7 = pt()
            outs[key] = (an, ds, vs, whole)
            if rnd:
                for s, dt in zip(stages, (c1 - c0, c2 - c1, c3 - c2, c4 - c3, c5 - c4, c6 - c5, c6 - c0, c7 - c6)):
                    times[(key, s)].append(dt / n * 1e3)
    w = outs["now"]
    same = all(
        all(json.dumps(p.to_dict(), sort_keys=True) == json.dumps(q.to_dict(), sort_keys=True)
            for p, q in zip(b[0], w[0]))
        and all(all(np.array_equal(getattr(p, f.name), getattr(q, f.name)) if f.name == "u"
                    else getattr(p, f.name) == getattr(q, f.name) for f in dc.fields(p)) for p, q in zip(b[1], w[1]))
        and all(p.verdict == q.verdict and p.errors == q.errors and p.amplitude == q.amplitude
                for vv in (b[2], w[2], b[3], w[3]) for p, q in zip(b[2], vv))
        for b in (outs["before"], outs["before 2nd"]))
    print(f"{'stage':28s} {'before':>8s} {'before 2nd':>10s} {'now':>8s}")
    for s in stages:
        bb, b2, ww = (float(np.median(times[(k, s)])) for k in keys)
        print(f"{s:28s} {bb:8.3f} {b2:10.3f} {ww:8.3f}")
    print(f"results equal (analyses, designs, validations): {'yes' if same else 'NO'} "
          f"(load {os.getloadavg()[0]:.2f})")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed repeats per measurement (median)")
    ap.add_argument("--chains", type=int, default=200, help="random chains in the batch")
    ap.add_argument("--quick", action="store_true", help="skip (a) and (b); use x = 0.3, 2 periods")
    ap.add_argument("--stages", action="store_true",
                    help="with --quick: only (e), the analytic and comparison stages before and after their lean pass")
    ap.add_argument("--rollout", action="store_true",
                    help="with --quick: only (f), issue 12's one batch per layout against its twin (padded groups)")
    ap.add_argument("--python", action="store_true",
                    help="with --quick: only (g), the chunk's stages before and after the Python pass outside MuJoCo")
    args = ap.parse_args(argv)
    if args.quick:
        x, periods = 0.3, 2.0
    else:
        shipped_models(args.repeat)
        x, periods = steps_vs_accuracy(max(1, args.repeat // 2))
    if args.stages:
        analytic_stages(args.chains, x, periods, args.repeat)
        return
    if args.rollout:
        one_batch_rollout(args.chains, x, periods, args.repeat)
        return
    if args.python:
        python_stages(args.chains, x, periods, args.repeat)
        return
    throughput(args.chains, x, periods, args.repeat)
    print()
    design_costs(min(args.chains, 100), x, periods, args.repeat)


if __name__ == "__main__":
    main()
