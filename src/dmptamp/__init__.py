"""dmptamp: task and motion planning with DMPs shaped by PI^BB and a learned action policy."""

__version__ = "0.1.0"
