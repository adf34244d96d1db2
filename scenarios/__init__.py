"""The shipped scenario presets, one TOML file each (docs/scenarios.md)."""
