"""Wheel meshes: the mesh record and its check, generators, file import and export."""
