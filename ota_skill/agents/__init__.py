"""Q-attention network, NBV and NBP layers, prioritised replay, TD losses and the agent interface."""
