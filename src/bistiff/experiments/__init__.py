"""The experiment file: load and validate a TOML experiment (config, experiment, fields), run one (runner)."""
