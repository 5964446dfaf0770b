"""Drake LeafSystems: thin adapters over the math floor."""
