"""Benchmark physzeros.identify against peer identification tools on simulated records.

Records: 44 random seeded 3-DoF chains (one rigid-body and two flexible modes,
eta in [0.2, 0.95], omega_v dt in [0.01, 0.05]), one-step pulse, simulated in
MuJoCo (RK4) through physzeros.algebra.chain / physzeros.physics.simulate when available, else
the exact RK4 map of physzeros.identify.discrete. Peers get 20 periods of the lowest
flexible mode and the true model order; ours gets the first 2 periods (and,
for reference, the 20), no order.

Peers
-----
ERA       control.eigensys_realization on the pulse response (Markov parameters
          y[1:]), default Hankel size (2r x 2r), and a hand-tuned variant on the
          response decimated so omega_v dt_dec ~ 0.5 with a 40 x 40 Hankel
LSCF      sdypy-EMA: LSCF poles on the FRF (FFT of y over FFT of u), selected
          near the FFT peaks; residues then by least squares
N4SID     nfoursid, 20 block rows, rank 6
FFT       peak picking on the FFT of y with the rigid-body ramp removed by a
          least-squares line fit, then least-squares residues

Every peer's residues come from the same linear least squares on the record
(exact held-force columns at the peer's frequencies, plus the rigid-body
column), so peers differ only in their frequencies. Run: ``python
scripts/bench_identify.py [--n 44] [--speed-only]``.

Speed against ERA (issue 12, goal 2)
------------------------------------
The first table times ours on the 2-period window of each chain under four
inputs (a one-step pulse, white noise, a chirp, a multisine), each against the
hand-tuned ERA on the same chain's pulse record, interleaved record by record
in one run (best of 5 per record, median over records), with the load average.

Profile notes (2-core machine, load average 5-7 from other jobs; 20 pulse
records, median of each stage's best of 5, wall ms):

    stage                          before          after
    order search: Gauss-Newton     3.9 (3 fits)    0.58 (1 fit)
    order search: starts           1.5 (3)         0.54 (1)
      of which the candidate pick  0.55            0.11
    Hankel subspace                0.65            0.44
    scaling, noise hint            0.39            0.29
    pruning + uncertainty          0.78            0.35
    total                          15.5            3.3
    hand-tuned ERA, same run       1.6             1.3

What made the difference: (1) a noise-free record goes straight to the order
its Hankel singular values show (a gap below 1e-9 of the largest) instead of
fitting 1, 2, ... modes; the search's own fit at that order, so the result is
bit-for-bit the same; (2) RK4's angle inversion stopped at its Newton fixed
point instead of running its 40 iterations (0.33 -> 0.1 ms per call, same
bits); (3) derivatives skipped where nobody reads them, and one covariance
instead of two; (4) for persistent inputs, MOESP's LQ factor instead of an
eigen-decomposition of the input's Gram matrix (3-4x less work in the start;
random inputs 10.5 -> 4.4 ms, rounding-level changes, tested against its
twin). Gauss-Newton from the subspace start takes one step on these records
(the start is already at ~1e-12), so fewer iterations is no lever; what
remains is one subspace SVD, one set of poles, one fit and its covariance,
about twice ERA's time on pulses. For persistent inputs the LQ factor of
the ~300 input lags and the lfilter recursions dominate.

Second pass (2-core machine, load average 5-6 from other jobs; mean wall ms per record of
each stage, 200 validation pulse records of 88 steps from bench_validate.py (c), and 60
persistent-input records of this script's chains, 20 each random / chirp / multisine;
before = the tree before the pass, in alternating runs):

    stage                          pulses, 88 steps     persistent inputs
                                   before   after       before   after
    Hankel subspace (LQ / SVD)     0.95     0.69        18.4     3.3
    RK4 angle inversion            0.76     0.32        0.38     0.44
    Gauss-Newton fit               1.51     1.28        2.6      3.5
    total                          6.1      4.9         24.0     9.7

What made the difference: (1) a persistent input's noise-free record of a small system
jumps from a subspace of 8 block rows over 8 samples per row before the full one (16 rows,
24 samples per row): the LQ factor of the input lags shrinks ~10x; the fit is kept only at
the precision floor, otherwise (noise, a rank beyond 8 rows, a weak direction below the
gap in the short window) the full subspace runs as before; rounding-level changes (1e-14
omega, 1e-13 residue), tested against ``small=False``; (2) the RK4 angle inversion's
Newton iterates alternate between two floats for ever on a third of the records: it stops
at the 2-cycle with the float the 40th iteration would give (same bits, tested); (3) least
squares through LAPACK's dgelsd directly (numpy's wrapper cost twice the solve at these
sizes; same bits, tested); (4) the free response's polynomial basis once per length. The
Gauss-Newton row is the mode responses (lfilter recursions, discrete.py), untouched here.
Ratios to ERA in the same run, two alternating runs each: random 6.4-8.3 (before 9.3-10.2),
chirp 7.0-8.8 (12.1-12.5), multisine 6.6-8.3 (10.0-10.6), pulse 2.0-2.6 (2.0-2.3);
accuracy unchanged (the same maxima to the digits printed, multisine zeros 9.68e-12
against 9.61e-12).

Third pass (issue 12 goal 2; 2-core machine shared with other jobs, load average 4.9; mean
wall ms per record of each stage, the fastest of 5 runs per record, 44 pulse records and 132
persistent-input records (44 each random / chirp / multisine) of this script's chains; before =
the tree before the pass, two alternating runs of each, the range over them):

    stage                          pulses               persistent inputs
                                   before     after     before     after
    Hankel subspace (factor, SVD)  0.33-0.36  0.30-0.33  2.2-2.5   0.28-0.29
    poles (TLS, eig)               0.19-0.20  0.16-0.19  0.23-0.27 0.15-0.16
    RK4 angle inversion            0.09       0.05-0.06  0.11-0.12 0.05
    candidate pick                 0.11-0.12  0.12-0.14  0         0
    Gauss-Newton fit               0.50-0.55  0.37-0.42  1.3-1.5   0.59-0.61
    pruning + covariance           0.13-0.14  0.12-0.14  0.14-0.16 0.12
    uncertainty                    0.07       0.06       0.08      0.06
    scale, noise hint              0.21-0.22  0.08-0.09  0.21-0.24 0.09
    validation of the arguments    0.05       0.03       0.05-0.06 0.03
    total                          1.80-1.96  1.43-1.61  4.5-5.1   1.49-1.55

(The persistent "before" means include the 9 chirp and 5 multisine records of 44 whose small
start missed and that ran the full subspace too.) Gauss-Newton evaluations of the mode
responses per record: pulses 2.2 (unchanged), random 4.0 -> 2.0, chirp 6.2 -> 2.8, multisine
5.4 -> 2.4. What made the difference:

- pulses (bit-identical, tested; tests/golden unchanged): the fit's mode responses skip the
  public functions' checks and conversions, with the record's integrator and input head known
  once (``discrete.responses_planned``); the rigid-body column by the real recursion of the
  same coefficients (the complex-step path's imaginary parts are exactly 0 there); the RK4
  angle inversion computes each part of R(jx) once per Newton iteration; the noise hint's two
  medians from one partition each; the covariance's R without Q; the pick's columns reused by
  the fit from its choice; the clipping check by one count; the subspace's SVDs, solves and
  eigen-decomposition through numpy's LAPACK gufuncs without numpy.linalg's wrappers; the free
  response's Hankel rows in one strided copy. Pulses keep every bit, so what
  remains is their one subspace SVD, one set of poles, two evaluations and their solves.
- persistent inputs (rounding-level changes, ~1e-13 omega, ~5e-13 residue, each tested against
  its twin): the small subspace factors 120-240 of the columns (every s-th time instant; the
  data equation holds column by column), 0.36 -> 0.20 ms against 200 columns and about 10x less
  than all of them on long records; its rank at a 1e-12 gap first (a chirp that reaches the
  modes late leaves them at 1e-11 .. 1e-9 of the largest singular value, below the 1e-9 gap:
  those records used to fall back to the full subspace); Gauss-Newton from the small start
  stops at a step rounding cannot resolve (1e-13 of the frequencies) instead of evaluating it,
  and does not halve a rejected step below 1e-11 (``lean_stop``).
Ratios to ERA in the same run (three alternating runs of each tree, load average 5.6-6.1, ERA
0.87-0.98 ms in all six): pulse 2.06-2.28 -> 1.62-1.65, random 3.08-3.48 -> 1.67-1.69, chirp
3.49-4.10 -> 1.77-1.83, multisine 3.27-3.71 -> 1.70-1.76; the accuracy maxima unchanged to the
digits printed (chirp omega 5.20e-11 -> 5.19e-11, multisine zeros 9.68e-12 -> 9.61e-12). Not met: at
fixed bits the pulses' remaining cost is their LAPACK calls and the numpy calls around them. ``lean_stop`` on
pulses too measured 1.53-1.62 of ERA (against 1.76-1.86 in the runs around it) but moves their
results by rounding (8e-14 omega, 1e-12 residue), and so the golden files' last digits; left
off for the lead to decide.

Fourth pass (issue 12 goal 2 and goal 1's identification share; 2-core machine shared with two
other jobs, load average 2.4-2.6; ``--stages``: mean wall ms per record of each stage, the fastest
of 5 runs per record, 44 pulse records and 132 persistent-input records; "before" = 3862afa, the
tree before the pass, copied out of git and run in the same process):

    stage                          pulses               persistent inputs
                                   before     after     before     after
    validation of the arguments    0.031      0.027     0.030      0.030
    scale, noise hint              0.090      0.064     0.095      0.072
    Hankel subspace (factor, SVD)  0.310      0.137     0.308      0.237
    poles (shift equations, eig)   0.180      0.085     0.173      0.167
    RK4 angle inversion            0.053      0.047     0.054      0.053
    candidate pick                 0.135      0         0          0
    Gauss-Newton fit               0.396      0.249     0.650      0.439
    pruning + covariance           0.131      0.085     0.132      0.098
    uncertainty                    0.054      0.050     0.056      0.056
    the rest (order, checks, ...)  0.172      0.136     0.169      0.162
    total                          1.55       0.88      1.67       1.32

What made the difference:

- pulses (rounding-level changes, each tested against its twin; tests/golden re-recorded in
  their own commits, every number that moved listed there): a free response's noise-free record
  starts from a Hankel matrix of 8 block rows (``fit._ROWS_LEAN``) at its exact rank, ``2 k`` for
  ``k`` flexible modes (the rigid-body polynomial is projected out), so its poles are the modes
  with no candidate to pick; the subspace's shift equations by least squares (normal equations,
  ``subspace.ls_shift``) instead of TLS at that rank; the Gauss-Newton step from that start
  (at 1e-15 .. 2e-12 of the frequencies) taken without evaluating it when below 1e-8 of every
  frequency (``take_small``: its second-order term is at most ~4e-13 of the record, ~1e-21 from a
  pulse's start), so one evaluation of
  the mode responses per record instead of 2.2; the full-size start stays as the fallback (no gap
  inside the 8 rows, a rank beyond them, a fit off the precision floor) and as the twin
  (``small=False``);
- persistent inputs: their small start takes its small steps unevaluated too (evaluations per
  record random 2.02 -> 1.14, chirp 2.77 -> 2.00, multisine 2.41 -> 1.70); the Hankel and input-lag
  rows as strided views (the same bits);
- both (the same bits, tested): the covariance's R from numpy's qr gufunc and numpy.triu's mask
  without their wrappers, the column norms and record norms with numpy's own arithmetic, no
  re-sort of a fit already in order, one ``catch_warnings`` per ``identify_many`` batch.

A try that did not stay: the Gauss-Newton step in one solve for (residues, residues x step) on
[dPhi, Phi] instead of the correction form (residues first, then the step on the residual) lost
precision: it solves for an O(1) right-hand side where the correction form solves for the
residual at rounding, and a mode whose residue is 1e-4 of the largest took the error of its
c / alpha (validation records' worst omega error 8.8e-14 -> 3.5e-13). Fewer columns or a shorter
window for the persistent start: less work in its factor, but more evaluations (no gain).

Ratios to ERA in three ``--speed-only`` runs and two interleaved with the tree before, load average
2.3-2.5 (ERA 0.84-0.89 ms): pulse 0.90-0.99, random 1.22-1.32, chirp 1.45-1.51, multisine 1.44-1.50
(the tree before, in six runs today: 1.59-1.70, 1.60-1.73, 1.72-1.89, 1.62-1.90). Accuracy
maxima: pulse omega 2.38e-12 (before 2.38e-12), residue 6.94e-12 (7.02e-12), zeros 4.33e-12
(4.32e-12); random 1.18e-11 / 7.25e-11 / 1.76e-11 (the same); chirp 5.19e-11 / 2.79e-10 /
7.04e-11 (the same); multisine 5.92e-12 / 4.40e-11 / 9.62e-12 (5.93e-12 / 4.41e-11 / 9.61e-12);
44/44 structures each. The two maxima that rose (pulse zeros 4.324 -> 4.333e-12, multisine zeros
9.605 -> 9.619e-12) are one record each, moved by rounding: over the 44 pulse records the new
path is better on 19-24 and worse on 17-24 of each error. ``scripts/bench_identify_many.py``
(identify_many on validate_many's 200 88-step pulse records, CPU time, the baseline interleaved):
0.83-0.89 -> 0.41-0.43 ms per record (0.48-0.51x, three runs, load average 1.8-2.2), accuracy against
the analyses omega 8.8e-14 -> 8.7e-14, residue 2.7e-14 -> 1.1e-14, 200/200 structures; there the
batch also computes all records' modal forms at their starts in one elementwise call, and their
poles' branches in another (the same bits as record by record, tested). In a cProfile of
validate_many(workers=1) on those 200 chains the identification is 14 % of the time (29 % before).

Fifth pass (issue 12 goal 2 for persistent inputs; 2-core machine shared with two other jobs,
load average 4.5; ``--stages 3aaa035``: mean wall ms per record, the fastest of 5 runs per record,
132 persistent-input records; "before" = 3aaa035, the tree before the pass, run in the same
process; pulses unchanged, bit for bit):

    stage                          persistent inputs
                                   before     after
    validation of the arguments    0.023      0.024
    scale, noise hint              0.076      0.074
    Hankel subspace (factor, SVD)  0.234      0.235
    poles (shift equations, eig)   0.180      0.121
    RK4 angle inversion            0.055      0.055
    Gauss-Newton fit               0.460      0.385
    pruning + covariance           0.102      0.065
    uncertainty                    0.049      0.050
    the rest (order, checks, ...)  0.164      0.159
    total                          1.34       1.17

What made the difference (the small persistent-input start only, ``fit._small_jump``; each change
rounding-level and tested against its twin, ``ls=False``, ``by_mode=False``, ``qr=False``):

- its shift equations by least squares (``subspace.ls_shift``, as the pulses' lean start) instead
  of TLS: two SVDs fewer per record;
- the fit's modal form (poles, residues and their derivatives) computed mode by mode in scalar
  arithmetic (``discrete.modal_form_by_mode``): the same formulas, 45 -> 9 us per evaluation under
  RK4 (about 60 array operations on two elements each), up to ~1e-15 from the array form;
- each Gauss-Newton evaluation's two SVD-based least-squares solves (dgelsd on Phi, then on J)
  replaced by one Householder QR of [Phi, dPhi] (``fit._qr_solve``: the residues from its leading
  triangle, the step from the triangle scaled by the residues, ``R diag(1, a)``, and ``Q^T r``),
  18-63 against 34-165 us on 300-2,000 samples, with the SVD-based solves as the fallback where a
  column is nearly dependent (below 1e-10 of its norm in the triangle) or a residue is 0;
- the covariance from that QR's triangle (permuted to J's order) instead of a second QR of J.

Mode-response evaluations per record are unchanged (random 1.16, chirp 2.00, multisine 1.68).
Ratios to ERA, ``--speed-only --baseline 3aaa035`` (both trees interleaved record by record in one
run): load average 2.1, ERA 0.92 ms: random 1.15 -> 1.05, chirp 1.41 -> 1.22, multisine 1.34 ->
1.19, pulse 0.86 / 0.90 (the same code); load average 4.0-4.6, ERA 0.88-0.90 ms, two runs:
random 1.26-1.33 -> 1.14-1.16, chirp 1.48-1.49 -> 1.37-1.38, multisine 1.46-1.50 -> 1.27-1.28.
Accuracy maxima (44 chains): random 1.18e-11 / 7.25e-11 / 1.76e-11 (omega / residue / zeros,
the same to the digits printed), chirp 5.19e-11 / 2.79e-10 / 7.05e-11 (zeros 7.04e-11 before),
multisine 5.95e-12 / 4.43e-11 / 9.62e-12 (5.92e-12 / 4.40e-11 before); each maximum is one record,
the same record before and after, moved by rounding (over the 44 records the new path is better
on 15-27 and worse on 13-24 of each error); 44/44 structures each. On 500 random persistent-input
records (``scripts/check_identify_lean.py --persistent-only --n 1000``, close modes, three
integrators) the new path and its twin agree within 0.11 (omega) and 0.18 (residue) standard
errors, with the same structures.

Tried and not kept: a shorter small window (7 or 6 samples per row instead of 8: a smaller factor,
but evaluations per record rise, random 1.16 -> 1.23 / 1.43, no gain measured) and fewer columns
(100: the same). Not met: persistent inputs stay at 1.05-1.38x ERA. What remains per record: the
input-lag factor (a QR of ~120-240 x 76, 0.14 ms, and its 18 x 18 SVD, 0.04 ms), a chirp's second
evaluation (its small start is at ~6e-7 of the frequencies, median, so one full step must be
evaluated), and ~0.35 ms of numpy calls around them (scaling, the checks, the uncertainty).

identify_many (``scripts/bench_identify_many.py``) is unchanged by this pass (the pulses' code is
the same): 0.38-0.39 ms per record at load 4.5, the baseline 3aaa035 the same. Its split, wall us
per record with timers around the stages (454 us in all): the batch's starts 210 (the stacked 18 x 18 SVDs 35-64, the columns at the starts 57,
the poles 44, the Hankel factors 33, the path checks 15), validation 25, scaling 45, the records'
own fit, pruning and checks ~170. The SVD is LAPACK's own time (dgesdd with U and V; a stack
costs what a loop costs); at fixed pulse bits no stage halves.

Sixth pass (issue 12 goal 2 for persistent inputs, a short one; 2-core machine shared with two
other jobs, load average 1.9-2.6; "before" = 16abd8f, the tree before the pass, timed interleaved
record by record in the same run). One change, in the small persistent-input start only: its
Gauss-Newton steps up to 1e-7 of the frequencies are taken unevaluated (``fit._STEP_TAKE_SMALL``;
the pulses' ``_STEP_TAKE``, 1e-8, before). Its second-order terms at that bound: ~2e-11 of the
record in the residual (5x below the precision floor), <= 6e-13 of the frequencies; measured on the
132 persistent-input records here against the twin (``_small_jump(..., take=_STEP_TAKE)``): omega
within 5.7e-14 of itself, residues within 2.5e-13 of the largest. Mode-response evaluations per
record: random 1.16 -> 1.07, chirp 2.00 -> 1.80, multisine 1.68 -> 1.50 (at 3e-7: omega moved by
5.7e-13, 0.76 standard errors; at 1e-6 the random and multisine maxima rose). On 300 random
persistent-input records (``scripts/check_identify_lean.py --persistent-only --n 600``, close modes,
three integrators) the path agrees with steps evaluated down to rounding within 0.24 (omega) and 0.56
(residue) standard errors (a noise-free record's standard errors are its rounding), with the same
structures; against the fifth pass's twins and the old bound together, within 0.33 and 0.31.

Ratios to ERA, ``--speed-only --baseline 16abd8f``, three runs (ERA 0.86-0.93 ms): random 1.08-1.11
-> 1.07-1.14 (its median record took one evaluation already: no change beyond the noise), chirp
1.23-1.32 -> 1.21-1.26, multisine 1.20-1.30 -> 1.16-1.26, pulse 0.88-0.96 / 0.92-0.97 (the same code,
tests/golden byte for byte). Accuracy maxima: random 1.18e-11 / 7.25e-11 / 1.76e-11, chirp 5.19e-11 /
2.79e-10 / 7.05e-11, multisine 5.95e-12 / 4.42e-11 / 9.62e-12 (residue 4.43e-11 before; the same
record), 44/44 structures each. ``--stages 16abd8f`` (load 1.9): the Gauss-Newton row 0.386 -> 0.375
ms; the rest of the table within its run-to-run noise (+-0.01 per row).

Tried and not kept: the small subspace's factor on exactly 120 (or 100, 160) time instants spread
evenly over the record (gathered by index into LAPACK's order) instead of every s-th of them (120-240):
the factor's columns fall from 120-240 to 120, but the gather costs what that saves and the
evaluations per record move by -0.05 .. +0.16 (mean ms per record: random 0.98 -> 0.97-1.03, chirp
1.14 -> 1.15-1.21, multisine 1.07 -> 1.09-1.15, one run); no gain. Seven block rows in the small subspace instead of
eight (``_ROWS_SMALL``; the factor 67 columns wide instead of 76): medians 2-6 % lower in one run
(random 0.90 -> 0.85, chirp 0.99 -> 0.97, multisine 0.97 -> 0.91 ms), evaluations 1.07 / 1.80 / 1.50 ->
1.07 / 1.91 / 1.59, multisine's residue maximum 4.42e-11 -> 4.44e-11; not kept: within two runs'
noise, and a rigid-body mode with three flexible ones (rank 8) would no longer fit in the rows and
would fall back to the full subspace (several times the time). Not met:
persistent inputs stay at 1.07-1.26x ERA. What remains per record (``--stages``): the input-lag QR
(dgeqrf of ~120-240 x 76, ~0.14 ms, at ~12 GFlop/s: flop-bound, only fewer rows or columns cut it,
and fewer cost evaluations) and its 18 x 18 SVD (0.04 ms), the one evaluation's mode responses and
QR (~0.25 ms), a chirp's second evaluation on 80 % of its records (its start in 8-sample rows at
1e-7 .. 1e-6), and ~0.35 ms spread thinly over numpy calls in the scaling, checks, pruning and
uncertainty (no single call above ~20 us).

Seventh pass (issue 12 goal 2 for persistent inputs; 2-core machine shared with two other jobs, load
average 2.8-3.6; "before" = 2550c41, the tree before the pass). Profiled first: cProfile over the 132
persistent-input records (about 30 numpy reductions and 25 small array constructions per record, and
threadpoolctl's set-and-restore of two BLAS libraries, ~9 us, inside every call), then line timings of
fit.py, subspace.py and discrete.py. ``--stages 2550c41``, two runs (load 3.0; both trees in one
process), mean wall ms per record:

    stage                          pulses               persistent inputs
                                   before     after     before       after
    validation of the arguments    0.022      0.018     0.026-0.031  0.020
    scale, noise hint              0.066      0.044     0.079-0.087  0.035
    Hankel subspace (factor, SVD)  0.137-0.141 0.132-0.142 0.251-0.267 0.190-0.195
    poles (shift equations, eig)   0.084-0.086 0.080-0.086 0.128-0.143 0.100-0.103
    RK4 angle inversion            0.047      0.020-0.023 0.059-0.064 0.022
    Gauss-Newton fit               0.261-0.263 0.228-0.245 0.400-0.415 0.277-0.288
    pruning + covariance           0.084-0.089 0.072-0.078 0.070-0.078 0.035-0.036
    uncertainty                    0.043-0.044 0.037-0.041 0.050-0.056 0.038-0.040
    the rest (order, checks, ...)  0.134-0.137 0.100-0.107 0.167-0.185 0.100-0.104
    total                          0.886-0.887 0.732-0.787 1.23-1.33    0.82-0.84

What made the difference (each bit for bit, tested against the code it replaces, unless said):

- work whose result is not read, skipped: the noise hint (two partitions of the record) computed on
  first read (``_Record.sigma_hint``; a noise-free record from rest fitted by a lean start never reads
  it), the fit's Jacobian made only where read (a QR-factored fit reads its width,
  ``_Fit.n_cols``), no scan for a persistent force's head and tail (it changes at its last step),
  and no BLAS limit to set and restore where every BLAS library is on one thread already
  (``cores.one_blas_thread``, ~9 -> ~1 us per call);
- numpy's Python wrappers and calls on two-element arrays replaced by what they compute:
  ``numpy.triu`` in the QR solve (15-20 us per evaluation: its wrapper), ``numpy.finfo``,
  ``numpy.angle``, ``numpy.diag``; on Python floats (IEEE double, the same operations and
  comparisons, NaN passed through): the RK4 angle inversion of a few angles (23 -> 5 us), the
  complex-form test, the flexible angles of a small subspace, a Gauss-Newton step's relative size,
  ``_prune``'s test of a fit with no weak residue and ``_check_significant``'s residue test;
  ``_validate`` from each array's extremes (finiteness, zeros and the clipping levels: 4 passes over
  the record fewer); the small start's ``[U^T H^T]`` written from the strided views straight into
  LAPACK's order (two copies fewer);
- the one rounding-level change: the small start's input-lag factor (the QR of 120-240 x 76) by
  LAPACK's blocked dgeqrt (8 columns per block) instead of dgeqrf, 0.6-0.85x its time (~20 us per
  record measured in place; ``subspace.r_factor(blocked=True)``, ``fit._small_jump(blocked=False)``
  is the twin). Against the tree before, on the 132 persistent-input records: omega within 1e-13 of
  itself, residues within 5.6e-13 of the largest; on 300 random persistent-input records
  (``scripts/check_identify_lean.py --persistent-only --n 600``) the small start and its twins (now
  dgeqrf too) agree within 0.16 (omega) and 0.24 (residue) standard errors, the same structures.
  Mode-response evaluations per record: random 1.07 -> 1.02, chirp 1.80 -> 1.82, multisine 1.50.

Ratios to ERA, ``--speed-only --baseline 2550c41``, three runs (load 2.8-2.9, ERA 0.79-0.92 ms):
pulse 0.74-0.78 (before 0.88-0.94), random 0.81-0.85 (1.03-1.11), chirp 0.97-1.00 (1.19-1.28),
multisine 0.90-0.96 (1.16-1.24); ``--baseline 3862afa``, four runs (load 3.1-3.6, ERA 0.81-0.95 ms):
pulse 0.75-0.82, random 0.85-0.87, chirp 0.98-1.04, multisine 0.96-0.98 (3862afa: 1.62-1.72,
1.67-1.74, 1.83-1.96, 1.75-1.89). Accuracy maxima (omega / residue / zeros): random 1.17e-11 /
7.22e-11 / 1.75e-11 (before 1.18e-11 / 7.25e-11 / 1.76e-11), chirp 5.19e-11 / 2.79e-10 / 7.04e-11
(7.05e-11), multisine 5.95e-12 / 4.47e-11 / 9.60e-12 (4.42e-11, 9.62e-12): each one record moved by
rounding; 44/44 structures each; pulses bit for bit (tests/golden unchanged). Chirps sit at ERA's
time (0.97-1.04 in seven runs): their median record takes two evaluations (18 of 44 take one, 18
two, 8 three or four), because the small start's precision is the ratio of the first singular value
below the rank gap to the last above it (1e-9 .. 4e-3 on chirps: the weak mode's singular value at
1e-11 .. 1e-9 of the largest in 8-sample rows). Tried and not kept: dgesvd or scipy's dgesdd for the
18 x 18 SVD (no faster than numpy's gufunc, 29-31 us), dgeqrt for the N x 5 QR of each evaluation
(slower than dgeqrf with dormqr). What remains per persistent record (~0.8 ms): the input-lag QR
(~90 us) and its SVD (~30 us), the poles (~50 us, half of it the 6 x 6 eig), each evaluation's four
first-order recursions (~18 us each on 1,100 samples) and QR (~28 us), and ~0.3 ms of numpy and
Python calls of a few us each.

Eighth pass (issue 12 goal 2 for chirps; 2-core machine shared with other jobs, load average 1.6-2.2;
"before" = ce3c87e, the seventh pass, interleaved record by record in the same run). Profiled first
(cProfile over the 44 chirp records, by tottime, per record: the input-lag factor ~110 us, the
recursions ~100 us over 7.4 lfilter calls, the 18 x 18 SVD, the evaluations' QR solves, then calls of
a few us). One change, in the small persistent-input start only (``fit._chord``, ``_STEP_CHORD``): a
Gauss-Newton step above ``_STEP_TAKE_SMALL`` but at most 4e-6 of the frequencies (a chirp's small start
is 1e-7 .. 1e-6 off) is evaluated without derivatives (Phi alone: two recursions instead of four, no
QR; 55 us against 96 + 22 us on 871 samples), the residual there at the step's own residues, and the
next step comes from the first evaluation's QR (``Q^T r`` by its reflectors, its triangle scaled by
the new residues): a chord step, off by ~omega T rel_step (<= ~2e-4) of itself. It is taken unevaluated
where it is within ``_STEP_TAKE_SMALL``, its second order within ``_SECOND_ORDER_MAX`` and its error
omega T rel_step rel_step2 within ``_STEP_ROUNDING`` (1e-13); otherwise (no descent, a larger next step)
the step is evaluated in full as before (the twin ``_small_jump(..., chord=False)``; a refused chord
leaves the twin's fit bit for bit, tested). On the 132 records every chord tried was taken: evaluations
with derivatives per record random 1.02 -> 1.00, chirp 1.82 -> 1.39 (plus 0.43 without), multisine 1.50
-> 1.18 (plus 0.32). Against the twin: omega within 7.7e-15 of itself, residues within 5.8e-14 of the
largest; the standard errors (a noise-free record's rounding) within 1.5e-4 on chirps and 8e-3 on one
multisine record, where the residual sum of squares at the precision floor is itself known to ~1-2 %
(the exact residual at either path's frequencies differs from either path's linearised one by that);
``scripts/check_identify_lean.py --persistent-only`` (4.): within 0.005 / 0.01 standard errors on 300
random records, 0.021 / 0.035 on 500 (seed 8), the same structures. A bound of 6e-6 or 1.2e-5 takes two
chirp records more (1.34 evaluations) and moves omega by up to 3.5e-14: not kept.
``--stages ce3c87e`` (load 2.1, one run; mean over the 132 persistent-input records, most of which take no
chord): the Gauss-Newton row 0.309 -> 0.290 ms, the other rows and the total (0.913 / 0.913) within their noise.

Ratios to ERA, ``--speed-only --baseline ce3c87e``, thirteen runs (load 0.7-2.2, ERA 0.81-1.20 ms; three
of them with the trees' order reversed, the baseline timed first in each record): chirp 0.89-0.97
(before 0.92-1.00; 0.91-0.92 / 0.92-0.96 reversed), multisine 0.84-0.96 (0.87-0.98), random 0.80-0.88
(0.76-0.85: the same path, the tree timed first runs ~2 % slower), pulse 0.73-0.83 (0.74-0.82, the same
code); ``--baseline 2550c41``, two runs (load 1.9-2.0): chirp 0.92 / 0.92 (2550c41: 1.22 / 1.20),
multisine 0.88 / 0.85, random 0.83 / 0.80, pulse 0.77 / 0.75. Accuracy maxima the same to the digits
printed (chirp 5.19e-11 / 2.79e-10 / 7.04e-11), 44/44 structures each; pulses bit for bit (tests/golden
unchanged). What remains: a chirp still costs ~0.08 ms more than a random record (0.39 evaluations with derivatives more, for records
whose small start is above 4e-6 off, and the chord's own 0.43 x ~80 us); per evaluation the four
complex lfilter recursions (~12 us each on 871 samples, ~14 ns a sample in scipy's generic filter loop:
one call on stacked inputs does not apply, the poles differ) and the modal form (~11 us); the
input-lag QR (flop-bound) and the 18 x 18 SVD. Also (bit for bit, tested): each evaluation's derivative
responses in the recursions' own memory (``discrete.responses_of_modal_form``: two complex temporaries fewer, ~2 us).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from physzeros.identify import discrete  # noqa: E402
from physzeros.identify import identify  # noqa: E402
from physzeros.algebra.modal import ModalModel  # noqa: E402


INPUTS = ("pulse", "random", "chirp", "multisine")


def two_period_input(kind: str, n: int, dt: float, w_max: float, rng) -> np.ndarray:
    """The force over the 2-period window: a one-step pulse, white noise, a chirp up to
    0.75 w_max, or a multisine of 9 random-phase tones in 0.1 .. 2 w_max (N)."""
    t = np.arange(n) * dt
    if kind == "pulse":
        u = np.zeros(n)
        u[0] = 1.0
        return u
    if kind == "random":
        return rng.standard_normal(n)
    if kind == "chirp":
        return np.sin(0.75 * w_max * t**2 / t[-1])
    return sum(np.sin(w * t + rng.uniform(0, 2 * np.pi)) for w in np.linspace(0.1, 2.0, 9) * w_max)


def make_records(n: int, seed: int = 2024):
    """(true ModalModel, u, y, dt, integrator, n_2periods, {input kind: (u, y) over 2 periods}) per chain."""
    rng = np.random.default_rng(seed)
    try:
        import mujoco

        from physzeros.algebra.chain import design_chain
        from physzeros.physics.build import to_xml
        from physzeros.physics.simulate import simulate

        source = "MuJoCo RK4"
    except Exception as exc:  # pragma: no cover - depends on the tree
        mujoco = None
        source = f"discrete.py RK4 map (simulator unavailable: {exc})"
    out = []
    for _ in range(n):
        eta = rng.uniform(0.2, 0.95)
        wv = rng.uniform(0.5, 5.0)
        wu = eta * wv
        res = np.array([1.0, *(rng.uniform(0.2, 1.0, 2) * rng.choice([-1.0, 1.0], 2))])
        dt = rng.uniform(0.01, 0.05) / wv
        n20 = int(np.ceil(20 * 2 * np.pi / wu / dt))
        n2 = int(np.ceil(2 * 2 * np.pi / wu / dt))
        u = np.zeros(n20)
        u[0] = 1.0
        other = {}
        if mujoco is not None:
            spec = design_chain(eta=eta, omega_v=wv, residues=res, integrator="RK4", timestep=dt)
            model = mujoco.MjModel.from_xml_string(to_xml(spec))
            rec = simulate(model, u)
            y, dt, integ = rec.y, rec.dt, rec.integrator
            for kind in INPUTS[1:]:
                uk = two_period_input(kind, n2, dt, wv, rng)
                other[kind] = (uk, simulate(model, uk).y)
        else:
            y = res @ discrete.mode_responses([0.0, wu, wv], u, dt, integrator="RK4")
            integ = "RK4"
            for kind in INPUTS[1:]:
                uk = two_period_input(kind, n2, dt, wv, rng)
                other[kind] = (uk, res @ discrete.mode_responses([0.0, wu, wv], uk, dt, integrator="RK4"))
        other["pulse"] = (u[:n2], y[:n2])
        out.append((ModalModel(np.array([0.0, wu, wv]), res), u, y, dt, integ, n2, other))
    return out, source


def ls_residues(omegas_flex, u, y, dt, integrator):
    """Residues by linear least squares at given flexible frequencies (+ rigid-body mode)."""
    om = np.concatenate([[0.0], np.sort(np.abs(omegas_flex))])
    Phi = discrete.mode_responses(om, u, dt, integrator=integrator).T
    a = np.linalg.lstsq(Phi, y, rcond=None)[0]
    return ModalModel(om, a)


def flexible_from_discrete_poles(p, dt, k=2):
    """The k upper-half-plane discrete poles with the largest angle, as rad/s (zoh: angle/dt)."""
    p = np.asarray(p, dtype=complex)
    up = p[p.imag > 1e-12]
    if up.size < k:
        raise RuntimeError(f"only {up.size} oscillating pole pairs in the realization")
    ang = np.sort(np.angle(up))[-k:]
    return ang / dt


def peer_era_default(u, y, dt, integ):
    import control

    sysd, _ = control.eigensys_realization(y[1:], 6)
    return ls_residues(flexible_from_discrete_poles(np.linalg.eigvals(sysd.A), dt), u, y, dt, integ)


def peer_era_tuned(u, y, dt, integ, w_guess):
    import control

    q = max(1, int(round(0.5 / (w_guess * dt))))
    yy = y[1::q]
    sysd, _ = control.eigensys_realization(yy, 6, m=40, n=min(40, (yy.size - 1) // 2 - 1))
    return ls_residues(flexible_from_discrete_poles(np.linalg.eigvals(sysd.A), q * dt), u, y, dt, integ)


def fft_peaks(u, y, dt, k=2):
    t = np.arange(y.size) * dt
    A = np.column_stack([np.ones_like(t), t])
    r = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
    nfft = 8 * y.size
    Y = np.abs(np.fft.rfft(r * np.hanning(r.size), nfft))
    w = 2 * np.pi * np.fft.rfftfreq(nfft, dt)
    Y[w < 2 * np.pi / (y.size * dt)] = 0.0
    peaks = [i for i in range(1, Y.size - 1) if Y[i] > Y[i - 1] and Y[i] >= Y[i + 1]]
    if len(peaks) < k:
        raise RuntimeError(f"only {len(peaks)} spectral peaks")
    best = sorted(peaks, key=lambda i: Y[i])[-k:]
    return np.sort(w[best])


def peer_fft(u, y, dt, integ):
    return ls_residues(fft_peaks(u, y, dt), u, y, dt, integ)


def peer_lscf(u, y, dt, integ):
    import sdypy.EMA as EMA

    n = y.size
    U = np.fft.rfft(u)
    Y = np.fft.rfft(y)
    f = np.fft.rfftfreq(n, dt)
    guess_hz = fft_peaks(u, y, dt) / (2 * np.pi)
    lo, hi = 0.5 * guess_hz[0], 1.5 * guess_hz[-1]
    sel = (f >= lo) & (f <= hi)
    model = EMA.Model(frf=(Y / U)[sel][None, :], freq=f[sel], lower=lo, upper=hi, pol_order_high=30, frf_form="receptance")
    model.get_poles(show_progress=False)
    # sdypy's stabilisation keeps only poles with damping > 0, none on undamped data;
    # take the highest-order LSCF poles nearest the FFT peaks instead
    poles = np.asarray(model.all_poles[-1])
    poles = poles[np.isfinite(poles) & (poles.imag > 0)]
    if poles.size < 2:
        raise RuntimeError("LSCF returned fewer than 2 oscillating poles")
    w = np.abs(poles)
    pick = [w[np.argmin(np.abs(w - 2 * np.pi * g))] for g in guess_hz]
    return ls_residues(np.array(pick), u, y, dt, integ)


def peer_n4sid(u, y, dt, integ):
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    df = pd.DataFrame({"u": u, "y": y})
    sid = NFourSID(df, output_columns=["y"], input_columns=["u"], num_block_rows=20)
    sid.subspace_identification()
    ss, _ = sid.system_identification(rank=6)
    return ls_residues(flexible_from_discrete_poles(np.linalg.eigvals(ss.a), dt), u, y, dt, integ)


def errors(true: ModalModel, got: ModalModel):
    """(max rel omega error, max residue error / max|residue|, max rel zero error, structure equal)."""
    if got.n_modes != true.n_modes:
        return np.inf, np.inf, np.inf, False
    e_om = float(np.max(np.abs(got.omegas[1:] - true.omegas[1:]) / true.omegas[1:]))
    e_al = float(np.max(np.abs(got.residues - true.residues)) / np.max(np.abs(true.residues)))
    zt, zg = true.zeros(), got.zeros()
    e_z = max((abs(a.s - b.s) / abs(a.s) for a, b in zip(zt, zg)), default=0.0) if len(zt) == len(zg) else np.inf
    return e_om, e_al, float(e_z), got.structure() == true.structure()


def _quiet() -> None:
    """Peers warn and draw progress bars; keep the table readable."""
    warnings.simplefilter("ignore")
    os.environ.setdefault("TQDM_DISABLE", "1")


def speed_against_era(recs, repeats: int, baseline=None) -> None:
    """Goal 2 of issue 12: our median time on 2-period records of each input against the
    hand-tuned ERA's on the pulse record, measured interleaved record by record in this run
    (each time the best of ``repeats``, so that a busy machine's spikes drop out).
    ``baseline``: ``(name, identify)`` of another tree, timed interleaved too (rows "input @ name")."""
    print(f"\nSpeed against hand-tuned ERA, interleaved in one run (best of {repeats} per record); "
          f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}")
    t_era = []
    trees = [("", identify)] + ([baseline] if baseline else [])
    rows = [(kind, tag, fn) for kind in INPUTS for tag, fn in trees]
    t_ours: dict = {(k, t): [] for k, t, _ in rows}
    errs: dict = {(k, t): [] for k, t, _ in rows}
    for true, u, y, dt, integ, n2, other in recs:
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            peer_era_tuned(u, y, dt, integ, true.omegas[-1])
            best = min(best, time.perf_counter() - t0)
        t_era.append(best)
        for kind, tag, ident in rows:
            uk, yk = other[kind]
            best = np.inf
            got = None
            for _ in range(repeats):
                t0 = time.perf_counter()
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        got = ident(uk, yk, dt, integrator=integ).model
                except Exception:  # a failure is an accuracy result (inf), timed all the same
                    got = None
                best = min(best, time.perf_counter() - t0)
            t_ours[kind, tag].append(best)
            errs[kind, tag].append(errors(true, got) if got is not None else (np.inf, np.inf, np.inf, False))
    era = float(np.median(t_era))
    print(f"{'input':18s} {'ours ms':>8s} {'ERA ms':>8s} {'ratio':>6s} {'omega max':>10s} {'resid max':>10s} {'zeros max':>10s} {'struct':>7s}")
    for kind, tag, _ in rows:
        e = np.array([x[:3] for x in errs[kind, tag]])
        st = sum(x[3] for x in errs[kind, tag])
        ours = float(np.median(t_ours[kind, tag]))
        label = f"{kind} @ {tag}" if tag else kind
        print(f"{label:18s} {1e3 * ours:8.2f} {1e3 * era:8.2f} {ours / era:6.2f} {e[:, 0].max():10.2e} {e[:, 1].max():10.2e} "
              f"{e[:, 2].max():10.2e} {st:4d}/{len(recs):<2d}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


#: The stages of the per-stage table: (module attribute path, label), timed exclusive of the stages inside them.
STAGES = (
    ("identify.fit._validate", "validation of the arguments"),
    ("identify.fit._scale", "scale, noise hint"),
    ("identify.fit._subspace", "Hankel subspace (factor, SVD)"),
    ("identify.subspace.Subspace.poles", "poles (shift equations, eig)"),
    ("identify.fit.omegas_from_angles", "RK4 angle inversion"),
    ("identify.fit._pick", "candidate pick"),
    ("identify.fit._varpro", "Gauss-Newton fit"),
    ("identify.fit._prune", "pruning + covariance"),
    ("identify.fit._uncertainty", "uncertainty"),
    ("identify.fit.identify", "the rest (order choice, checks, result)"),
)


def stage_table(package: str, recs, kinds, repeats: int) -> dict:
    """Mean wall ms per record of each stage of ``package``'s identify (``physzeros`` or a baseline copy),
    the fastest of ``repeats`` runs per record, each stage exclusive of the stages it calls."""
    import importlib

    totals: dict = {}
    stack: list = []
    patched = []

    def timed(owner, name, label):
        f = getattr(owner, name)

        def g(*a, **k):
            t0 = time.perf_counter()
            stack.append(0.0)
            try:
                return f(*a, **k)
            finally:
                dt = time.perf_counter() - t0
                inner = stack.pop()
                run[label] = run.get(label, 0.0) + dt - inner
                if stack:
                    stack[-1] += dt

        patched.append((owner, name, f))
        setattr(owner, name, g)

    for path, label in STAGES:
        *mod, cls_or_fn = path.split(".")
        owner = importlib.import_module(".".join([package, *mod[:2]]))
        if len(mod) > 2:  # a class attribute
            owner = getattr(owner, mod[2])
        if hasattr(owner, cls_or_fn):
            timed(owner, cls_or_fn, label)
    ident = importlib.import_module(f"{package}.identify.fit").identify
    out: dict = {}
    try:
        for kind in kinds:
            sums: dict = {}
            for true, u, y, dt, integ, n2, other in recs:
                uk, yk = other[kind]
                best: dict | None = None
                for _ in range(repeats):
                    run: dict = {}
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        ident(uk, yk, dt, integrator=integ)
                    if best is None or sum(run.values()) < sum(best.values()):
                        best = run
                for k, v in (best or {}).items():
                    sums[k] = sums.get(k, 0.0) + v
            out[kind] = {k: 1e3 * v / len(recs) for k, v in sums.items()}
    finally:
        for owner, name, f in reversed(patched):
            setattr(owner, name, f)
    return out


def print_stages(recs, repeats: int, baseline: str | None) -> None:
    """The per-stage table: this tree's identify against ``baseline``'s (a git revision), pulses and the
    persistent inputs (random, chirp, multisine together), the two trees one after the other in this process."""
    import tempfile
    from pathlib import Path

    from bench_identify_many import baseline_package

    groups = {"pulses": ("pulse",), "persistent inputs": INPUTS[1:]}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": "physzeros"}
        if baseline and baseline_package(baseline, Path(tmp)) is not None:
            trees = {f"{baseline}": "pz_baseline", **trees}
        tabs = {name: stage_table(pkg, recs, INPUTS, repeats) for name, pkg in trees.items()}
    print(f"\nPer stage, mean wall ms per record (fastest of {repeats} per record); load average {os.getloadavg()[0]:.2f}")
    head = "".join(f" {g + ': ' + t:>30s}" for g in groups for t in trees)
    print(f"{'stage':40s}{head}")
    labels = [label for _, label in STAGES]
    for label in labels + ["total"]:
        cells = []
        for g, kinds in groups.items():
            for t in trees:
                if label == "total":
                    v = np.mean([sum(tabs[t][k].values()) for k in kinds])
                else:
                    v = np.mean([tabs[t][k].get(label, 0.0) for k in kinds])
                cells.append(f" {v:30.3f}")
        print(f"{label:40s}{''.join(cells)}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=44, help="number of chains")
    ap.add_argument("--repeats", type=int, default=5, help="timings per record in the speed table (best taken)")
    ap.add_argument("--speed-only", action="store_true", help="only the speed table against ERA")
    ap.add_argument("--stages", nargs="?", const="3862afa", default=None, metavar="REV",
                    help="only the per-stage table, against git revision REV (default 3862afa; '' for none)")
    ap.add_argument("--baseline", default=None, metavar="REV",
                    help="the speed table also times git revision REV's identify, interleaved (rows 'input @ REV')")
    args = ap.parse_args(argv)
    _quiet()
    recs, source = make_records(args.n)
    print(f"{len(recs)} records from {source}; peers: 20 periods, order given; ours: 2 periods, order found")
    if args.stages is not None:
        print_stages(recs, args.repeats, args.stages)
        return
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        baseline = None
        if args.baseline:
            from bench_identify_many import baseline_package

            if baseline_package(args.baseline, Path(tmp)) is not None:
                import importlib

                baseline = (args.baseline, importlib.import_module("pz_baseline.identify.fit").identify)
        speed_against_era(recs, args.repeats, baseline)
    if args.speed_only:
        return
    print()

    def ours2(u, y, dt, integ, n2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return identify(u[:n2], y[:n2], dt, integrator=integ).model

    def ours20(u, y, dt, integ, n2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return identify(u, y, dt, integrator=integ).model

    tools = {
        "physzeros (2 periods)": ours2,
        "physzeros (20 periods)": ours20,
        "ERA default": lambda u, y, dt, i, n2: peer_era_default(u, y, dt, i),
        "ERA decimated": None,
        "LSCF (sdypy-EMA)": lambda u, y, dt, i, n2: peer_lscf(u, y, dt, i),
        "N4SID (nfoursid)": lambda u, y, dt, i, n2: peer_n4sid(u, y, dt, i),
        "FFT peaks + LS": lambda u, y, dt, i, n2: peer_fft(u, y, dt, i),
    }
    header = f"{'tool':24s} {'ok':>5s} {'omega med':>10s} {'omega max':>10s} {'resid med':>10s} {'resid max':>10s} {'zeros med':>10s} {'zeros max':>10s} {'struct':>7s} {'ms/rec':>8s}"
    print(header)
    print("-" * len(header))
    for name, fn in tools.items():
        eo, ea, ez, st, times, fails = [], [], [], 0, [], {}
        for true, u, y, dt, integ, n2, _ in recs:
            t0 = time.perf_counter()
            try:
                if name == "ERA decimated":
                    # the hand tuning: decimate by the (known) highest frequency
                    got = peer_era_tuned(u, y, dt, integ, true.omegas[-1])
                else:
                    got = fn(u, y, dt, integ, n2)
            except Exception as exc:  # a peer failing on one record is a result, not a crash
                key = f"{type(exc).__name__}: {str(exc)[:60]}"
                fails[key] = fails.get(key, 0) + 1
                continue
            times.append(time.perf_counter() - t0)
            o, a, z, s = errors(true, got)
            eo.append(o)
            ea.append(a)
            ez.append(z)
            st += s
        def fmt(v, f):
            return f"{f(v):10.2e}" if v else f"{'-':>10s}"
        print(
            f"{name:24s} {len(eo):5d} {fmt(eo, np.median)} {fmt(eo, np.max)} {fmt(ea, np.median)} {fmt(ea, np.max)} "
            f"{fmt(ez, np.median)} {fmt(ez, np.max)} {st:4d}/{len(recs):<2d} {1e3 * np.median(times) if times else float('nan'):8.2f}"
        )
        for key, count in fails.items():
            print(f"{'':24s} failed on {count} records: {key}")


if __name__ == "__main__":
    main()
