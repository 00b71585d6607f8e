.. Generated from data/loop_speed.json by python -m rs3kit.experiments.doc_tables render; do not edit.

.. list-table:: One rollout, N x M x T = 256 x 8 x 10, measured by ``python benchmarks/loop_speed.py`` on AMD EPYC, 2 cores, load average 5.27, 5.76, 5.92, 2026-12-22
   :header-rows: 1
   :widths: 70 15 15

   * - rollout
     - ms
     - ratio
   * - fused kernel, ``OpenLoopPolicy`` (``CompiledRollout``, the threads its work picks: 1)
     - 0.130
     - 1x
   * - the same, ``num_threads=1``
     - 0.129
     - 1.0x
   * - the same, ``num_threads=2``
     - 0.136
     - 1.0x
   * - fused, a ``SymbolicPolicy`` and a ``SymbolicCost`` with only their symbolic terms
     - 0.129
     - 1.0x
   * - stepped, symbolic model (``compile_rollout(..., stepped=True)``)
     - 2.00
     - 15x
   * - stepped, symbolic model, a numpy open-loop ``Policy``
     - 1.89
     - 15x
   * - stepped, a numpy ``Dynamics`` of the same equations, numpy policy
     - 2.14
     - 16x
   * - stepped, a ``SymbolicPolicy`` with only ``symbolic_control``
     - 16.5
     - 128x
   * - stepped, a ``SymbolicCost`` with only the symbolic terms
     - 15.7
     - 122x
