"""Learning the preshaping parameters from measured runs (Shiller & Chang 1995, sec. 3).

* :mod:`~preshape.learning.search`: :func:`learn`, the model-based trust-region search
  (never worse than no preshaping), with :class:`LearnOptions`;
* :mod:`preshape.learning._trials`, :mod:`preshape.learning._surrogate`: its trials and its
  surrogate step;
* :mod:`~preshape.learning.log`: :class:`Trial`, :class:`LearningResult` and the JSON-lines
  trial log (resume);
* :mod:`~preshape.learning.identification`: :func:`identify` from one run, and the
  closed-loop models of the search;
* :mod:`~preshape.learning.studies`: the cost map (Fig. 8), transfer to another path,
  structure choice;
* :mod:`~preshape.learning.common`: the cost and the references every tool shares.

Learning knows nothing of scenario files (:func:`preshape.scenario.learn_scenario` does).
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

# each name loads its module on first use
__getattr__, __dir__ = lazy_namespace(__name__, {
    "common": ("CHOICES", "STRUCTURE_TYPES", "ise", "plant_cost", "quiet_unsettled", "reference_for"),
    "identification": ("Identification", "error_derivative", "fit_closed_loop", "identify",
                       "law_regressors"),
    "log": ("LOG_FORMAT", "LOG_VERSION", "LearningResult", "Trial"),
    "search": ("LearnOptions", "learn"),
    "studies": ("CostMap", "StructureChoice", "TransferResult", "choose_structure", "cost_map",
                "cost_map_figures", "plot_cost_map", "transfer"),
})

if TYPE_CHECKING:
    from .common import CHOICES, STRUCTURE_TYPES, ise, plant_cost, quiet_unsettled, reference_for
    from .identification import (Identification, error_derivative, fit_closed_loop, identify,
                                 law_regressors)
    from .log import LOG_FORMAT, LOG_VERSION, LearningResult, Trial
    from .search import LearnOptions, learn
    from .studies import (CostMap, StructureChoice, TransferResult, choose_structure, cost_map,
                          cost_map_figures, plot_cost_map, transfer)

__all__ = ["CHOICES", "CostMap", "Identification", "LOG_FORMAT", "LOG_VERSION", "LearnOptions",
           "LearningResult", "STRUCTURE_TYPES", "StructureChoice", "Trial", "TransferResult",
           "choose_structure", "cost_map", "cost_map_figures", "error_derivative",
           "fit_closed_loop", "identify", "ise", "law_regressors", "learn", "plant_cost",
           "plot_cost_map", "quiet_unsettled", "reference_for", "transfer"]
