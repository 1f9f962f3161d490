"""nudgebot: robots that take physical correction from people and tell their LLM planner."""

from nudgebot.errors import NudgebotError

__all__ = ["NudgebotError", "__version__"]
__version__ = "0.1.0"
