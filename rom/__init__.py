"""flapper-rom: reduced-order FSI model of reed valves."""
