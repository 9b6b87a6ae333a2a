"""Collision-GraspNet (thesis §4.3) and what it is measured against and used for: the network
(:mod:`.net`), training and testing on COL shards (:mod:`.train`), the analytic baselines MFCM and
occlusion-aware (:mod:`.filters`), refinement of colliding proposals (:mod:`.refine`), and stages 2-3 on
predicted grasps (:mod:`.on_predictions`)."""
