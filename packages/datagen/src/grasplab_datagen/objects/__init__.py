"""Where an object is born: sources, repair to one watertight piece, physical properties, hulls."""
