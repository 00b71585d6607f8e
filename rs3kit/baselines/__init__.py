"""Baselines that RS3 is compared with.

:mod:`rs3kit.baselines.sdpg`: the risk-sensitive Sample-based Distributional
Policy Gradient of Singh, Zhang and Chen (2020), the RL baseline of the RS3
paper's Table 1 (needs torch; imported only when used).
"""

__all__: list[str] = []
