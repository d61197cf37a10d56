"""deltacosim orchestrator: SSP reading and writing, the master algorithm, recording, metrics, CLI."""

__version__ = "0.1.0"
