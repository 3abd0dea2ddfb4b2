"""The analytic side of one experiment: MJCF -> linearisation -> modal model -> zeros and the paper's view.

:func:`analyze` is what ``physzeros analyze`` prints.
"""

from __future__ import annotations

import functools
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from physzeros.errors import InputError, LinearizationWarning, ModelError, NotPaperSystemError, PhyszerosError
from physzeros.physics.linearize import Linearization, _linearize_batched, linearize
from physzeros.physics.mjcf import load_model
from physzeros.algebra.damping import DampedAnalysis, damped_analysis
from physzeros.algebra.modal import (_BY_ROOTS, ModalModel, fill_S_roots_many, undecided_by_roots_many,
                                     undecided_roots)
from physzeros.algebra.paper import PaperView, paper_view, paper_views

__all__ = ["Analysis", "analyze", "analyze_many", "analyze_mjmodel"]


@dataclass(frozen=True)
class Analysis:
    """The analytic view of one actuator/sensor pair of one model.

    Attributes
    ----------
    model_name : str
        The file's name (or the model's name when built in code).
    linearization : Linearization
        M (kg), K (N/m), b, c through MuJoCo, and whether it was exact.
    modal : ModalModel
        All modes, cancelled ones included (zeros come from its minimal form).
    paper : PaperView or None
        The paper's view; None when the model is not its system.
    paper_reason : str or None
        Why ``paper`` is None.
    damped : DampedAnalysis or None
        Poles, complex-residue modes, typed zeros and the damping kind when
        the model has damping (then ``modal`` and ``paper`` describe the
        same model with its damping removed); None for an undamped model.
    undecided : str or None
        Why double precision leaves the zeros' types or existence open
        (:meth:`~physzeros.algebra.modal.ModalModel.undecided`, or a
        cancellation :meth:`~physzeros.algebra.modal.ModalModel.minimal` cannot
        decide); then ``paper`` is None, ``paper_reason`` is this reason and
        the zeros must not be typed. Only from ``analyze_mjmodel(...,
        keep_undecided=True)`` (a sweep's row); otherwise such a model raises.
    """

    model_name: str
    linearization: Linearization
    modal: ModalModel
    paper: PaperView | None
    paper_reason: str | None
    damped: DampedAnalysis | None = None
    undecided: str | None = None

    @functools.cached_property
    def minimal(self) -> ModalModel:
        """``modal.minimal()``, computed once (the design, the paper's view and the comparison all read it)."""
        return self.modal.minimal()

    @property
    def actuator(self) -> str:
        return self.linearization.actuator

    @property
    def sensor(self) -> str:
        return self.linearization.sensor

    def to_dict(self) -> dict:
        """The JSON object of ``physzeros analyze --json`` (the documented contract and more)."""
        if self.damped is not None:
            return self._damped_dict()
        d: dict[str, Any] = {"model": self.model_name, "actuator": self.actuator, "sensor": self.sensor}
        d.update(self.modal.to_dict())
        d["cancelled_omegas"] = [float(w) for w in self.modal.cancelled_omegas()]
        d["paper"] = None if self.paper is None else self.paper.to_dict()
        d["paper_reason"] = self.paper_reason
        d["linear"] = bool(self.linearization.linear)
        d["note"] = self.linearization.note
        return d

    def _damped_dict(self) -> dict:
        """A damped model's JSON: the damped fields, and the undamped model under "undamped"."""
        assert self.damped is not None
        d: dict[str, Any] = {"model": self.model_name, "actuator": self.actuator, "sensor": self.sensor}
        d.update(self.damped.to_dict())
        und = self.modal.to_dict()
        und["cancelled_omegas"] = [float(w) for w in self.modal.cancelled_omegas()]
        und["paper"] = None if self.paper is None else self.paper.to_dict()
        und["paper_reason"] = self.paper_reason
        d["undamped"] = und
        d["linear"] = bool(self.linearization.linear)
        d["note"] = self.linearization.note
        return d


def analyze_mjmodel(mjmodel, *, name: str, actuator: str | None = None, sensor: str | None = None,
                    keep_undecided: bool = False) -> Analysis:
    """:func:`analyze` for a compiled ``mujoco.MjModel``.

    ``keep_undecided``: a model whose zeros double precision leaves open is
    returned with the reason in :attr:`Analysis.undecided` (and
    ``paper_reason``), its modes intact, instead of raised (a sweep writes
    such a configuration's row with a null structure).
    """
    with warnings.catch_warnings():
        # the non-linearity is reported in Analysis.linearization.note; the
        # CLI prints it, library users read it there
        warnings.simplefilter("ignore", LinearizationWarning)
        lin = linearize(mjmodel, actuator=actuator, sensor=sensor)
    return _analysis_of(lin, name=name, keep_undecided=keep_undecided)


def analyze_many(mjmodels, *, names, keep_undecided: bool = False) -> list[Analysis]:
    """``[analyze_mjmodel(m, name=n, keep_undecided=...) for m, n in zip(mjmodels, names)]`` (each model's one
    actuator and one sensor), with the models of one layout linearised together
    (:func:`~physzeros.physics.linearize.linearize_many`), their modal models
    built together by size (:meth:`~physzeros.algebra.modal.ModalModel.from_matrices_many`)
    and the paper's views computed for all at once (:func:`~physzeros.algebra.paper.paper_views`): the same bits.

    The first model that ``analyze_mjmodel`` refuses raises its error, as the
    loop would, and every warning is issued in the loop's order (each model's
    are recorded and issued in its turn; a batch of views that warned is
    computed again one view at a time). A model the batched linearisation
    leaves to the one-model path gets ``analyze_mjmodel`` itself.
    """
    mjmodels, names = list(mjmodels), list(names)
    if len(names) != len(mjmodels):
        raise InputError(f"names has {len(names)} entries for {len(mjmodels)} models: give one name per model")
    lins = _linearize_batched(mjmodels, None, None)
    modals = _modals_stacked(lins)
    # per model: (Analysis, exception or (modal, minimal) to view, its warnings)
    first = _each_recorded(lambda m, n, lin, modal: (
        analyze_mjmodel(m, name=n, keep_undecided=keep_undecided) if lin is None
        else _modal_of(lin, name=n, keep_undecided=keep_undecided, modal=modal, defer=True)),
        zip(mjmodels, names, lins, modals))
    # the deferred models' roots of N(S) at once (fill_S_roots_many: each one's S_roots() bits, into its memo;
    # should that warn, each model solves its own), then each model's S_roots() in its turn (its errors its own)
    deferred = [i for i, (got, _) in enumerate(first) if isinstance(got, tuple) and len(got) == 3]
    with warnings.catch_warnings(record=True) as wf:
        warnings.simplefilter("always")
        filled = fill_S_roots_many([first[i][0][0] for i in deferred], [first[i][0][1] for i in deferred])
    if wf:
        for modal in filled:
            del modal.__dict__["_S_roots_memo"]
    ready = []
    for i, (got, wr) in zip(deferred, _each_recorded(
            lambda i: _roots_of(lins[i], name=names[i], keep_undecided=keep_undecided, modal=first[i][0][0],
                                minimal=first[i][0][1]), ((i,) for i in deferred))):
        first[i] = (got, first[i][1] + wr)
        if isinstance(got, tuple) and len(got) == 3:
            ready.append(i)
    # the roots' rounding tests of those at once (each model's undecided() answer; should they warn, each
    # model's test again in its turn, its warnings its own, as for the views below)
    with warnings.catch_warnings(record=True) as wd:
        warnings.simplefilter("always")
        whys = undecided_by_roots_many([first[i][0][0] for i in ready], [first[i][0][1] for i in ready])
    def undecided_of(k, i):
        modal, minimal, _ = first[i][0]
        why = (undecided_roots(minimal.omegas, minimal.residues, minimal.residue_errors, modal.S_roots())
               if wd else whys[k])
        return _undecided_of(lins[i], name=names[i], keep_undecided=keep_undecided, modal=modal, minimal=minimal,
                             undecided=why)

    for i, (got, wi) in zip(ready, _each_recorded(undecided_of, enumerate(ready))):
        first[i] = (got, first[i][1] + wi)
    todo = [i for i, (got, _) in enumerate(first) if isinstance(got, tuple)]
    views: dict = {}
    with warnings.catch_warnings(record=True) as ws:
        warnings.simplefilter("always")
        batch = paper_views([first[i][0][0] for i in todo], minimals=[first[i][0][1] for i in todo])
    if not ws:
        views = {i: (v, []) for i, v in zip(todo, batch)}
    else:  # which view warned is not known: each one again, its warnings its own
        for i in todo:
            with warnings.catch_warnings(record=True) as wi:
                warnings.simplefilter("always")
                v: Any
                try:
                    v = paper_view(first[i][0][0], minimal=first[i][0][1])
                except PhyszerosError as exc:
                    v = exc
            views[i] = (v, list(wi))
    out = []
    for i, ((got, ws1), lin, n) in enumerate(zip(first, lins, names)):
        _reissue(ws1)
        if isinstance(got, BaseException):
            raise got
        if not isinstance(got, tuple):
            out.append(got)
            continue
        view, ws2 = views[i]
        _reissue(ws2)
        out.append(_analysis_of(lin, name=n, keep_undecided=keep_undecided, first=got, view=view))
    return out


def _each_recorded(fn, argses) -> list:
    """``[(fn(*args), its warnings) for args in argses]``, in order, where ``fn(*args)`` may be the exception it
    raised (the caller raises it in its turn, as the loop would), and its warnings are every one it issued
    (``"always"``). One log records them all, each call's warnings the part recorded in its turn;
    :func:`_each_recorded_apart` (the twin, tested) gives each call a log of its own."""
    out = []
    with warnings.catch_warnings(record=True) as log:
        warnings.simplefilter("always")
        for args in argses:
            at = len(log)
            try:
                got = fn(*args)
            except Exception as exc:  # noqa: BLE001 - raised in its turn by the caller, as the loop raises it
                got = exc
            out.append((got, log[at:]))
    return out


def _each_recorded_apart(fn, argses) -> list:
    """:func:`_each_recorded` with a warnings log per call (its twin)."""
    out = []
    for args in argses:
        with warnings.catch_warnings(record=True) as ws:
            warnings.simplefilter("always")
            try:
                got = fn(*args)
            except Exception as exc:  # noqa: BLE001 - as there
                got = exc
        out.append((got, list(ws)))
    return out


def _reissue(caught) -> None:
    """Issue recorded :class:`warnings.WarningMessage` objects again, in order."""
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=3)


def _modals_stacked(lins) -> list:
    """Per linearisation, its ``ModalModel.from_matrices`` built with the others of its size
    (:meth:`~physzeros.algebra.modal.ModalModel.from_matrices_many`'s stacked models, the same bits), or None
    where the one-model path answers (no linearisation, or one the stack leaves to it)."""
    out: list = [None] * len(lins)
    by_size: dict = {}
    for i, lin in enumerate(lins):
        if lin is not None:
            by_size.setdefault(np.shape(lin.M), []).append(i)
    for idx in by_size.values():
        try:
            stack = [np.array([np.asarray(getattr(lins[i], f), dtype=float) for i in idx]) for f in "MK"]
            weights = [np.array([np.asarray(getattr(lins[i], f), dtype=float).ravel() for i in idx]) for f in "bc"]
        except ValueError:  # weights of another size than M's: the one-model path refuses them
            continue
        for i, modal in zip(idx, ModalModel._stacked(*stack, *weights)):
            out[i] = modal
    return out


def _modal_of(lin: Linearization, *, name: str, keep_undecided: bool, modal: ModalModel | None = None,
              defer: bool = False):
    """The first part of :func:`_analysis_of`: ``(modal, minimal)`` for the paper's view, or the undecided
    model's Analysis (with ``keep_undecided``); raises what :func:`analyze_mjmodel` raises before its view.
    ``modal``: ``ModalModel.from_matrices`` of the linearisation, when built already (:func:`_modals_stacked`).
    ``defer``: where the roots' rounding test decides, ``(modal, minimal, _BY_ROOTS)``, the roots and their
    test left to the caller (:func:`analyze_many`: :func:`_roots_of`, then :func:`_undecided_of` of
    :func:`~physzeros.algebra.modal.undecided_by_roots_many`'s answer)."""
    if modal is None:
        modal = ModalModel.from_matrices(lin.M, lin.K, lin.b, lin.c)
    minimal = None
    try:
        # raises where paper_view's own first reduction would, with the same message (undecided() reduces first too)
        minimal = modal.minimal()
        if defer and modal._undecided_early(minimal) is _BY_ROOTS:
            return modal, minimal, _BY_ROOTS
        undecided = modal.undecided(minimal=minimal)  # a zero whose type rounding leaves open is not typed (issue 13)
    except ModelError as exc:  # a cancellation double precision cannot decide
        if not keep_undecided:
            raise
        undecided = str(exc)
    return _undecided_of(lin, name=name, keep_undecided=keep_undecided, modal=modal, minimal=minimal,
                         undecided=undecided)


def _roots_of(lin: Linearization, *, name: str, keep_undecided: bool, modal: ModalModel, minimal):
    """A deferred model's roots of N(S), as :meth:`~physzeros.algebra.modal.ModalModel.undecided` computes them
    before its test: ``(modal, minimal, _BY_ROOTS)`` again, or what :func:`_modal_of` makes of their refusal."""
    try:
        modal.S_roots()
    except ModelError as exc:  # as in _modal_of
        if not keep_undecided:
            raise
        return _undecided_of(lin, name=name, keep_undecided=keep_undecided, modal=modal, minimal=minimal,
                             undecided=str(exc))
    return modal, minimal, _BY_ROOTS


def _undecided_of(lin: Linearization, *, name: str, keep_undecided: bool, modal: ModalModel, minimal, undecided):
    """:func:`_modal_of`'s answer once ``undecided`` (:meth:`~physzeros.algebra.modal.ModalModel.undecided`'s) is known."""
    if undecided is not None:
        if not keep_undecided:
            raise ModelError(undecided)
        return Analysis(model_name=name, linearization=lin, modal=modal, paper=None, paper_reason=undecided,
                        undecided=undecided)
    return modal, minimal


def _analysis_of(lin: Linearization, *, name: str, keep_undecided: bool, first=None, view=None) -> Analysis:
    """The analysis of one linearisation: modal model, minimal form, undecided zeros, paper's view, damping.

    ``first``: :func:`_modal_of`'s ``(modal, minimal)`` and ``view``: the
    paper's view of them (or the error ``paper_view`` raises), when the
    caller computed them already (:func:`analyze_many`).
    """
    if first is None:
        first = _modal_of(lin, name=name, keep_undecided=keep_undecided)
        if isinstance(first, Analysis):
            return first
    modal, minimal = first
    if view is None:
        try:
            view = paper_view(modal, minimal=minimal)
        except NotPaperSystemError as exc:
            view = exc
    if isinstance(view, NotPaperSystemError):
        view, reason = None, str(view)
    elif isinstance(view, BaseException):
        raise view
    else:
        reason = None
    damped = damped_analysis(lin.M, lin.C, lin.K, lin.b, lin.c) if lin.damped else None
    out = Analysis(model_name=name, linearization=lin, modal=modal, paper=view, paper_reason=reason, damped=damped)
    out.__dict__["minimal"] = minimal  # the cached property's value, computed once above
    return out


def analyze(path: str | os.PathLike, *, actuator: str | None = None, sensor: str | None = None) -> Analysis:
    """Linearise the MJCF file at ``path`` through MuJoCo and classify its zeros.

    Raises
    ------
    ModelError, UnsupportedModelError, SelectionError
        See :func:`physzeros.physics.linearize.linearize`; also a ModelError
        when double precision leaves a zero's type or existence open
        (:meth:`physzeros.algebra.modal.ModalModel.undecided`).
    """
    return analyze_mjmodel(load_model(path), name=Path(path).name, actuator=actuator, sensor=sensor)
