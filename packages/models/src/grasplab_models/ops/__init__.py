"""PointNet++ operations shared by the models: FPS, ball query, grouping, set abstraction, feature
propagation (pure PyTorch, with compiled CPU kernels for the index ops)."""
