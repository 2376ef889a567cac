"""`scarab preflight`: the checklist a crew runs before a boat goes on the water
(docs/operator-guide.md). `config.py` holds its `preflight:` section, `checks.py`
the pure verdicts, `probe.py` what it measures on the link and the perception
stream, `command.py` the command."""
