"""physzeros: zeros of undamped spring-mass systems, classified by the three-DoF paper's closed
forms and confirmed by MuJoCo simulation.

The pipeline, one module per stage::

    MJCF file --linearize--> (M, K, b, c) --modal--> ModalModel --> zeros, types, paper view
    MJCF file --simulate---> Response(u, y, dt) --identify--> ModalModel --'
                                                   validate = compare the two

Modal algebra (pure numpy)
--------------------------
ModalModel            frequencies (rad/s) and residues; N(S), zeros, types, minimal form
Zero                  one zero: s (rad/s) and its type (MMP, RMP, RNMP, CMP, CNMP)
PaperView             the paper's kappa, eta, case, panel, break-away, re-join, transition
paper_view            ModalModel -> PaperView (NotPaperSystemError says why not)
classify_closed_form  vectorised structure codes from (kappa, eta, alpha_v)
classify_by_roots     the same from batched roots of N(S) (the independent twin)
STRUCTURES            the zero structures the paper's system can have, by code

Models
------
ChainSpec             a free three-mass chain: masses, springs, actuator and sensor weights
to_xml                ChainSpec -> MJCF text (deterministic)
design_chain          a chain with prescribed eta, omega_v and residues (inverse design)
chain_matrices        ChainSpec -> (M, K, b, c) by hand
analyze               MJCF file -> Analysis (modal model, zeros, paper view)
Linearization         M, K, b, c of an MJCF model through MuJoCo (physzeros.linearize.linearize)

Simulation and identification
-----------------------------
Response              a record: t, u, y, dt and its sampling convention
Identification        an identified ModalModel with standard errors and how its order was chosen
Validation            analytic vs identified: errors, structures, verdict

The functions of these stages keep their modules' names, so they are imported
from them (the package does not shadow its modules):
``physzeros.simulate.simulate`` / ``simulate_many``, ``physzeros.identify.identify``,
``physzeros.linearize.linearize``, ``physzeros.validate.validate`` / ``validate_many``.

Studies and pictures (submodules)
---------------------------------
physzeros.placement   scan actuator/sensor placements of a chain, ranked
physzeros.study       TOML study files; physzeros.sweep runs them (Parquet, Dask, resume)
physzeros.locus       zero loci over alpha_v; physzeros.plot draws loci, Figure 2, pole-zero maps
physzeros.testing     assert_zeros_match, assert_structure, assert_validates for users' tests
physzeros.errors      the exceptions (all subclass PhyszerosError and a built-in) and warnings

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (the seed paper); THEORY.md.
"""

from physzeros.analysis import Analysis
from physzeros.analysis import analyze
from physzeros.chain import ChainSpec
from physzeros.chain import chain_matrices
from physzeros.chain import design_chain
from physzeros.chain import to_xml
from physzeros.errors import PhyszerosError
from physzeros.identify import Identification
from physzeros.linearize import Linearization
from physzeros.modal import ModalModel
from physzeros.modal import Zero
from physzeros.paper import STRUCTURES
from physzeros.paper import PaperView
from physzeros.paper import classify_by_roots
from physzeros.paper import classify_closed_form
from physzeros.paper import paper_view
from physzeros.simulate import Response
from physzeros.validate import Validation

__version__ = "0.1.0"

__all__ = [
    "Analysis",
    "analyze",
    "ChainSpec",
    "chain_matrices",
    "design_chain",
    "to_xml",
    "PhyszerosError",
    "Identification",
    "Linearization",
    "ModalModel",
    "Zero",
    "STRUCTURES",
    "PaperView",
    "classify_by_roots",
    "classify_closed_form",
    "paper_view",
    "Response",
    "Validation",
]
