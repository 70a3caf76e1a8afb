"""Moves to and from other software: which parts of a path go into a .chan, a raw move or a
glTF animation, evaluated at frames or as exact cubic segments; the formats themselves are
written and read by `motionpath.io` (nukechan, dragonframe, csvimport, gltf). See
docs/interop.md."""
