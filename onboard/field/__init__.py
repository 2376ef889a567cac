"""Field tools for real boats: autopilot parameter files (`scarab params`).

Pure parts (parsing, diffing, rendering) are apart from the MAVLink I/O
(`param_link`), so they are tested directly."""
