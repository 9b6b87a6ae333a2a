"""Contact-GraspNet (thesis §4.1.2): the network (:mod:`.net`) and its training and predictions on views
stores (:mod:`.train`)."""
