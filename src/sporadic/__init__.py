"""sporadic: robots that learn on their own and from each other by sporadic imitation.

Layers (imports run one way): ``world`` <- ``skills`` <- ``strategy`` <- ``imitation``
<- ``experiments`` <- ``report`` / ``cli``.
"""

__version__ = "0.1.0"
