"""Run configurations of the published runs A-G (data package: TOML files only)."""
