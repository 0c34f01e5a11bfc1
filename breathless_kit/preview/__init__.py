"""Previews: the meshcat stage scene and animations, matplotlib joint plots."""
