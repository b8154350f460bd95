"""The YADE engine: a plugin (facetlaw), its YADE-free numerics (kernel) and scripts."""
