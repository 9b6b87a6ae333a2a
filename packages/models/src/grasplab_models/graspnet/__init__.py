"""The GraspNet baseline (Fang et al. 2020; thesis §4.1.1) and the GraspNet-1Billion root: the network
(:mod:`.net`), training on views stores (:mod:`.train`) or on a GraspNet-1Billion root with its own labels
(:mod:`.root`), and any model's predictions over such a root as graspnet-baseline dumps them (:mod:`.dumps`)."""
