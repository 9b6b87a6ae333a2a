"""The numbers the thesis reports (chapter 5), to print next to ours. Facts, not settings.

Keys follow our preset and split names. Sources: Tables 5.1-5.3 (GraspNet-1Billion AP on the
RealSense test splits), Table 5.7 (ACRONYM-FORK01-COL test), Table 5.8 and Fig. 5.5 (1.8M
Contact-GraspNet proposals on GraspNet-1Billion), Table 5.9 (refinement).
"""

from __future__ import annotations

AP_TABLES: dict[str, dict[str, float]] = {
    # Table 5.1
    "graspnet (thesis' own implementation)": {"seen": 13.411, "similar": 10.723, "novel": 3.250},
    "graspnet": {"seen": 24.597, "similar": 20.214, "novel": 4.793},
    "graspnet+mfcm": {"seen": 41.956, "similar": 37.293, "novel": 12.148},
    # Table 5.2 (Contact-GraspNet trained on ACRONYM-FORK01; all GraspNet objects novel to it)
    "contact-graspnet": {"seen": 9.642, "similar": 12.238, "novel": 3.700},
    "contact-graspnet + th 0.18/0.15": {"seen": 9.859, "similar": 12.496, "novel": 3.997},
    "contact-graspnet + depth augmentation": {"seen": 10.184, "similar": 11.840, "novel": 4.052},
    "contact-graspnet + depth augmentation + th 0.18/0.15": {"seen": 14.260, "similar": 15.417, "novel": 5.270},
    # Table 5.3
    "contact-graspnet-crv": {"seen": 8.282, "similar": 11.127, "novel": 3.776},
    "contact-graspnet-crv + depth augmentation + th 0.18/0.15": {"seen": 8.602, "similar": 11.272, "novel": 3.912},
}
"""GraspNet-1Billion AP rows of Tables 5.1-5.3."""

COLLISION_TABLE_5_7: dict[str, dict[str, float | int]] = {
    # preset: set, accuracy, precision colliding / valid, recall colliding / valid
    "cgn-baseline": {"set": 0, "accuracy": 0.678, "p_col": 0.700, "p_val": 0.660, "r_col": 0.623, "r_val": 0.733},
    "cgn-pts-up": {"set": 1, "accuracy": 0.709, "p_col": 0.711, "p_val": 0.706, "r_col": 0.703, "r_val": 0.714},
    "cgn-rad-down": {"set": 1, "accuracy": 0.776, "p_col": 0.798, "p_val": 0.757, "r_col": 0.738, "r_val": 0.813},
    "cgn-pts-up-rad-down": {"set": 1, "accuracy": 0.811, "p_col": 0.794, "p_val": 0.830, "r_col": 0.839, "r_val": 0.783},
    "cgn-lr-up": {"set": 2, "accuracy": 0.798, "p_col": 0.796, "p_val": 0.799, "r_col": 0.800, "r_val": 0.800},
    "cgn-decay-up": {"set": 2, "accuracy": 0.823, "p_col": 0.809, "p_val": 0.840, "r_col": 0.846, "r_val": 0.800},
    "cgn-pts-up-rad-downdown": {"set": 2, "accuracy": 0.856, "p_col": 0.841, "p_val": 0.872, "r_col": 0.877, "r_val": 0.834},
    "cgn-lr-up-decay-up": {"set": 3, "accuracy": 0.869, "p_col": 0.860, "p_val": 0.879, "r_col": 0.882, "r_val": 0.857},
    "cgn-lr-cosine": {"set": 3, "accuracy": 0.859, "p_col": 0.868, "p_val": 0.850, "r_col": 0.847, "r_val": 0.871},
    "cgn-larger": {"set": 3, "accuracy": 0.873, "p_col": 0.851, "p_val": 0.900, "r_col": 0.906, "r_val": 0.841},
}
"""Table 5.7 (ACRONYM-FORK01-COL test set)."""

MFCM_TABLE_5_8 = {"colliding": {"precision": 0.527, "recall": 0.750, "support": 664145},
                  "valid": {"precision": 0.806, "recall": 0.606, "support": 1136279}}
"""Table 5.8: GraspNet-MFCM on 1.8M Contact-GraspNet proposals (GraspNet-1Billion scenes)."""

PRECISION_AT_RECALL_0_75 = {"cgn-larger": 0.583, "mfcm": 0.527}
"""Fig. 5.5: colliding-class precision at recall 0.750."""

REFINEMENT_TABLE_5_9 = {"attempted": 36808, "successful": 34896, "non_colliding": 19131, "still_grasping": 33727,
                        "fully_valid": 17962, "classifier_precision": 0.729, "classifier_recall": 0.531}
"""Table 5.9: refinement of proposals classified colliding (CGN-larger, 100 tries)."""
