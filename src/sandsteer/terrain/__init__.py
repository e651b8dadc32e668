"""Sand: the surface and the media presets."""
