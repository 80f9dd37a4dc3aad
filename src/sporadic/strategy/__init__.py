"""Strategy layer (Sec. 3.1): state abstraction, SMDP model, value iteration, drives."""

from sporadic.strategy.value_iteration import (
    STOPPING_RULES,
    VIResult,
    stack_transitions,
    value_iteration,
)

__all__ = ["STOPPING_RULES", "VIResult", "stack_transitions", "value_iteration"]
