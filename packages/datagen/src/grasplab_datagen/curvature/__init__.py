"""Curvature embedding (ACRONYM-FORK01-CRV / GraspNet-CRV, thesis §4.2): measure, colours, decimation."""
