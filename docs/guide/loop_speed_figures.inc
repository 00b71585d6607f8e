.. Generated from data/loop_speed.json by python -m rs3kit.experiments.doc_tables render; do not edit.

.. |speed-machine| replace:: AMD EPYC, 2 cores, load average 5.27, 5.76, 5.92, 2026-12-22
.. |speed-fused-ms| replace:: 0.130
.. |speed-fused-ratio| replace:: 1x
.. |speed-fused_1thread-ms| replace:: 0.129
.. |speed-fused_1thread-ratio| replace:: 1.0x
.. |speed-fused_2threads-ms| replace:: 0.136
.. |speed-fused_2threads-ratio| replace:: 1.0x
.. |speed-fused_user-ms| replace:: 0.129
.. |speed-fused_user-ratio| replace:: 1.0x
.. |speed-stepped_symbolic-ms| replace:: 2.00
.. |speed-stepped_symbolic-ratio| replace:: 15x
.. |speed-stepped_numpy_policy-ms| replace:: 1.89
.. |speed-stepped_numpy_policy-ratio| replace:: 15x
.. |speed-stepped_numpy_model-ms| replace:: 2.14
.. |speed-stepped_numpy_model-ratio| replace:: 16x
.. |speed-stepped_symbolic_policy-ms| replace:: 16.5
.. |speed-stepped_symbolic_policy-ratio| replace:: 128x
.. |speed-stepped_symbolic_cost-ms| replace:: 15.7
.. |speed-stepped_symbolic_cost-ratio| replace:: 122x
.. |speed-sample-ms| replace:: 0.169
.. |speed-update-ms| replace:: 0.0814
.. |speed-shape-ms| replace:: 0.0266
.. |speed-cvar-ms| replace:: 0.0793
.. |speed-step_fused-ms| replace:: 1.09
.. |speed-step_stepped-ms| replace:: 13.9
.. |speed-fused-threads| replace:: 1
