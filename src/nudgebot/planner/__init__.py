"""The LLM planner: prompts, reply parsing, backends, history and correction memory."""
