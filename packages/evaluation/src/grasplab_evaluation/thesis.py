"""The numbers the thesis reports (chapter 5), to print next to ours. Facts, not settings.

Every constant here has its source in :data:`SOURCES` (table or section, and the page of the
thesis, *6-DoF Grasp Learning in Partially Observable Cluttered Scenes*, TU Munich 2021; pages
from its lists of tables and figures). This module is the only place the project keeps them:
measured reports (``reports/*.json``, ``evaluation`` reports) hold measured fields only, and
tables print these next to ours with a note saying whether the two are comparable.

What the thesis' numbers are *on* (so that a table can say when ours are on something else):

* Tables 5.1-5.3: GraspNet-1Billion AP on the 90 test scenes (100-189), seen / similar / novel.
  The thesis does not name the camera. Its "GraspNet + MFCM" row (41.956 / 37.293 / 12.148)
  matches graspnet-baseline's README "In repo" row for the **Kinect** camera (42.02 / 37.35 /
  12.17), not the RealSense row (47.47 / 42.27 / 16.61).
* Table 5.7: ACRONYM-FORK01-COL (ShapeNetSem objects with ACRONYM's FleX grasps), the last 1000
  scenes x 12 views; models trained for about 30 epochs at batch 12.
* Table 5.8, Fig. 5.5-5.6: 1.8M Contact-GraspNet proposals on the GraspNet-1Billion test scenes,
  labelled colliding / valid on the scene meshes, classified by MFCM and by the best preset of each
  set (CGN-pts-up-rad-down, CGN-pts-up-rad-downdown, CGN-larger) trained on ACRONYM-FORK01-COL.
* Table 5.9: CGN-larger on a 9-scene subset of those proposals; a colliding proposal is perturbed
  at random within the trust region (0.261799 rad, 0.02 m) up to 100 times and the first try
  classified valid at the confidence threshold 0.5 is kept.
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
"""GraspNet-1Billion AP rows of Tables 5.1-5.3 (test scenes 100-189; camera not named, see the module doc)."""

AP_DATA = {"dataset": "GraspNet-1Billion", "scenes": "100-189 (90 test scenes)", "camera": "not named (matches Kinect)"}
"""What Tables 5.1-5.3 were measured on."""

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

COLLISION_TRAINING_5_7 = {"epochs": 30, "batch": 12, "test_samples": 12000}
"""How the Table 5.7 models were trained and tested (§5.3.1.1: "approximately 30 epochs", batch 12,
the last 1000 scenes x 12 views)."""

MFCM_TABLE_5_8 = {"colliding": {"precision": 0.527, "recall": 0.750, "support": 664145},
                  "valid": {"precision": 0.806, "recall": 0.606, "support": 1136279},
                  "confusion": {"tp_colliding": 497935, "fn_colliding": 166210, "fp_colliding": 447584,
                                "tn_colliding": 688695}}
"""Table 5.8: GraspNet-MFCM on 1.8M Contact-GraspNet proposals (GraspNet-1Billion scenes); the
confusion counts are the table's rows (actual colliding: 497935 predicted colliding, 166210 valid;
actual valid: 447584 predicted colliding, 688695 valid)."""

PREDICTIONS_5_3_2 = {"predictions": 1800424, "valid": 1136279, "colliding": 664145,
                     "generator": "the best Contact-GraspNet of Table 5.2", "scenes": "GraspNet-1Billion test scenes",
                     "presets": ("cgn-pts-up-rad-down", "cgn-pts-up-rad-downdown", "cgn-larger")}
"""§5.3.2.1: the proposals of stage 2, their labels on the meshes, and the presets classified (the best of
each set of Table 5.7)."""

WEIGHTED_5_3_2 = {"mfcm": {"weighted_accuracy": 0.668, "weighted_f1": 0.665},
                  "cgn-larger @ 0.046": {"threshold": 0.046, "precision": 0.555, "recall": 0.782,
                                         "weighted_accuracy": 0.708, "weighted_f1": 0.694},
                  "cgn-larger @ 0.5": {"threshold": 0.5, "precision": 0.744, "recall": 0.508,
                                       "weighted_accuracy": 0.703, "weighted_f1": 0.741}}
"""§5.3.2.3: colliding-class precision / recall and the weighted accuracy and F1 at two thresholds
(MFCM: its decision). With Table 5.8's supports, the CGN figures are the balanced accuracy (mean of the
two recalls) and the support-weighted F1; Table 5.8's own counts give MFCM a balanced accuracy of
0.678, not the 0.668 quoted (its weighted F1, 0.665, matches)."""

RECALL_AT_PRECISION_0_527 = {"cgn-larger": 0.816}
"""Fig. 5.5: CGN-larger's colliding-class recall at MFCM's precision 0.527."""

REFINEMENT_SUBSET_5_9 = {"scenes": (100, 114, 129, 130, 144, 159, 160, 174, 189), "predictions": 145934,
                         "colliding": 50461}
"""§5.3.3.1: the nine GraspNet-1Billion scenes whose predictions Table 5.9 refines, and their labels."""

PRECISION_AT_RECALL_0_75 = {"cgn-larger": 0.583, "mfcm": 0.527}
"""Fig. 5.5: **colliding**-class (class 1) precision at recall 0.750 (MFCM: its Table 5.8 point)."""

REFINEMENT_TABLE_5_9 = {"attempted": 36808, "successful": 34896, "non_colliding": 19131, "still_grasping": 33727,
                        "fully_valid": 17962, "classifier_precision": 0.729, "classifier_recall": 0.531}
"""Table 5.9: refinement of proposals classified colliding (CGN-larger, 100 tries)."""

REFINEMENT_SETTINGS_5_9 = {"search": "random", "accept": 0.5, "max_tries": 100, "rotation_rad": 0.261799,
                           "translation_m": 0.02}
"""§5.3.3.1: how Table 5.9 refined (random tries in the trust region, a try kept when classified valid
at the confidence threshold 0.5)."""

CRV_HOURS_ACRONYM_FORK01 = 160.0
"""§5.2.3: generating ACRONYM-FORK01-CRV "took around 160 hours" (hardware not stated)."""

CRV_HOURS_GRASPNET = 220.0
"""§5.2.3: generating GraspNet-CRV "took around 220 hours"."""

SECONDS_PER_PROPOSAL_CGN = 0.1
"""§5.3.3.2: "Classification of a single proposal takes on average around 0.1 sec" (hardware not stated)."""

SECONDS_PER_PROPOSAL_MFCM = 0.08
"""§5.3.3.2: "GraspNet-MFCM takes around 0.08 sec per sample"."""

TRAINING_CONTACT_GRASPNET = {"iterations": 144000, "batch": 3}
"""§4.1.2.4: Contact-GraspNet trained "Batch size is 3 for 144.000 iterations"."""

TRAINING_GRASPNET = {"epochs": 18, "batch": 2}
"""§5.1.1.1: the released GraspNet trained 18 epochs at batch 2 on GraspNet-1Billion."""

SOURCES: dict[str, str] = {
    "TRAINING_CONTACT_GRASPNET": "§4.1.2.4 (p. 35-37)",
    "TRAINING_GRASPNET": "§5.1.1.1 (p. 53-54)",
    "AP_TABLES": "Tables 5.1 (p. 54), 5.2 (p. 56), 5.3 (p. 60)",
    "AP_DATA": "§5.1.2.1 (the 90 test scenes), Table 5.1 (p. 54); camera: graspnet-baseline README, Kinect 'In repo' row",
    "COLLISION_TABLE_5_7": "Table 5.7 (p. 66)",
    "COLLISION_TRAINING_5_7": "§5.3.1.1 (p. 63-64)",
    "MFCM_TABLE_5_8": "Table 5.8 (p. 68)",
    "PREDICTIONS_5_3_2": "§5.3.2.1 (p. 67-68)",
    "WEIGHTED_5_3_2": "§5.3.2.3 (p. 68-70)",
    "RECALL_AT_PRECISION_0_527": "Fig. 5.5 (p. 69), colliding class",
    "REFINEMENT_SUBSET_5_9": "§5.3.3.1 (p. 70-72)",
    "PRECISION_AT_RECALL_0_75": "Fig. 5.5 (p. 69), colliding class",
    "REFINEMENT_TABLE_5_9": "Table 5.9 (p. 73)",
    "REFINEMENT_SETTINGS_5_9": "§5.3.3.1 (p. 70-72)",
    "CRV_HOURS_ACRONYM_FORK01": "§5.2.3 (p. 61-62)",
    "CRV_HOURS_GRASPNET": "§5.2.3 (p. 61-62)",
    "SECONDS_PER_PROPOSAL_CGN": "§5.3.3.2 (p. 72-73)",
    "SECONDS_PER_PROPOSAL_MFCM": "§5.3.3.2 (p. 72-73)",
}
"""Where each constant above is in the thesis (pages of sections are those of the neighbouring tables/figures)."""

# Figures of the reference implementations, not of the thesis (kept here so that no measured report
# carries them); each with its source.
CGN_SCENE_GENERATION_DAYS_10K = 3.0
"""Contact-GraspNet README: 10,000 scenes "take ~3 days in a single thread" (not the thesis)."""

CGN_TF_GPU_SECONDS_PER_SCENE = 0.2
"""Contact-GraspNet maintainer (issue #7): ~0.2 s per scene for one forward pass on a GPU (not the thesis)."""

REFERENCE_SOURCES: dict[str, str] = {
    "CGN_SCENE_GENERATION_DAYS_10K": "NVlabs/contact_graspnet README (scene generation)",
    "CGN_TF_GPU_SECONDS_PER_SCENE": "NVlabs/contact_graspnet issue #7 (maintainer)",
}
