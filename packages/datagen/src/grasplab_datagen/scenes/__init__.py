"""Cluttered scenes (ACRONYM-FORK01 and -COL): compose, filter grasps by collision, label, store.

Where things happen::

    assets.py    one library object with its grasps, fork contacts and collision geometry (cached)
    compose.py   objects dropped on a support box in stable poses, no interpenetration
    collide.py   the Panda collision mesh against a whole scene: broad phase + python-fcl
    label.py     FORK01 (collision-free successful grasps) and COL (1:1 colliding / valid)
    build.py     ``datagen scenes``: seeded scenes in parallel parts, resumable, one Zarr store
    export.py    Contact-GraspNet ``scene_contacts/*.npz`` export
    plot.py      ``datagen show-scene`` picture
"""
