"""The geometric cues a model sees: the ones ``train.cues`` switches off, and log V_prior appended.

A GEOM_METHODS model reads a photo's cues (``references.GEOM_CUE_NAMES``, then for
pairwise_two_view its item's two views) from the study. Training may switch some off
(:func:`with_cues_only`); the prior-relative methods see their prior as one more cue
(:func:`with_prior_cue`), at training and at prediction alike.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from .errors import InputError
from .references import GEOM_CUE_NAMES

#: Named sets of cues for ``train.cues`` besides "all": ``no_plate`` leaves out every plate cue
#: (synthfood's plates come in many sizes, so a model meant for real tables does without them).
CUE_SETS: dict[str, tuple[str, ...]] = {"no_plate": tuple(name for name in GEOM_CUE_NAMES if "plate" not in name)}


def cues_left_out(keep: Sequence[str]) -> list[str]:
    """The names of GEOM_CUE_NAMES not in ``keep``, in cue order."""
    kept = set(keep)
    return [name for name in GEOM_CUE_NAMES if name not in kept]


def with_cues_only(data, keep: Sequence[str]):
    """The study's pairs with every geometric cue outside ``keep`` set to 0 for training.

    Cues after the first len(GEOM_CUE_NAMES) columns (pairwise_two_view's) are kept. A cue
    constant over the training photos is switched off by the model's standardization
    (``ScaleMLP.set_standardization``), so its value at prediction time can never matter: the
    choice lives in the trained model, and prediction needs no setting of its own.
    """
    geom = np.array(data.geom, dtype=np.float32, copy=True)
    # pairwise_two_view's item cues follow the photo's own; train.cues names only the latter.
    if geom.ndim != 2 or geom.shape[1] < len(GEOM_CUE_NAMES):
        raise InputError(f"train.cues: the cue table has shape {geom.shape}, not (photos, >= {len(GEOM_CUE_NAMES)})")
    geom[:, [GEOM_CUE_NAMES.index(name) for name in cues_left_out(keep)]] = 0.0
    return replace(data, geom=geom)


def with_prior_cue(data, prior_ml):
    """The study's pairs with log V_prior (one per photo row, mL) appended to each photo's cues.

    A prior-relative model predicts log(V / V_prior); with the prior itself as a cue, a food
    that is small for its category (a small coin-scaled area for a large prior) is a linear
    read-out rather than a category lookup the network must learn from 75 items.
    """
    column = np.log(np.asarray(prior_ml, dtype=np.float64)).astype(np.float32)[:, None]
    return replace(data, geom=np.hstack([np.asarray(data.geom, np.float32), column]))
