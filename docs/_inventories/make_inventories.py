"""Write the small intersphinx inventories kept in the repository (the build is offline).

Each lists the numpy, scipy and torch objects rs3kit's docs refer to, with
their pages on the projects' sites. Run ``python make_inventories.py`` here
after adding a reference.
"""

from __future__ import annotations

import zlib
from pathlib import Path

HERE = Path(__file__).parent

ENTRIES = {
    "numpy": (
        "NumPy",
        "2.4",
        [
            ("numpy.ndarray", "py:class", "reference/generated/numpy.ndarray.html"),
            ("numpy.random.Generator", "py:class", "reference/random/generator.html"),
            (
                "numpy.random.SeedSequence",
                "py:class",
                "reference/random/bit_generators/generated/numpy.random.SeedSequence.html",
            ),
            ("numpy.random.default_rng", "py:function", "reference/random/generator.html"),
        ],
    ),
    "scipy": (
        "SciPy",
        "1.17",
        [
            (
                "scipy.linalg.solve_discrete_are",
                "py:function",
                "reference/generated/scipy.linalg.solve_discrete_are.html",
            ),
            ("scipy.stats.truncnorm", "py:data", "reference/generated/scipy.stats.truncnorm.html"),
        ],
    ),
    "torch": (
        "PyTorch",
        "2.13",
        [
            ("torch.nn.Module", "py:class", "generated/torch.nn.Module.html"),
            ("torch.func.vmap", "py:function", "generated/torch.func.vmap.html"),
            (
                "torch.func.functional_call",
                "py:function",
                "generated/torch.func.functional_call.html",
            ),
            (
                "torch.nn.utils.parameters_to_vector",
                "py:function",
                "generated/torch.nn.utils.parameters_to_vector.html",
            ),
            (
                "torch.nn.utils.vector_to_parameters",
                "py:function",
                "generated/torch.nn.utils.vector_to_parameters.html",
            ),
        ],
    ),
}


def main() -> None:
    """Write numpy.inv, scipy.inv and torch.inv next to this script."""
    for key, (project, version, entries) in ENTRIES.items():
        header = (
            "# Sphinx inventory version 2\n"
            f"# Project: {project}\n# Version: {version}\n"
            "# The remainder of this file is compressed using zlib.\n"
        )
        body = "".join(f"{name} {role} 1 {uri} -\n" for name, role, uri in entries)
        (HERE / f"{key}.inv").write_bytes(header.encode() + zlib.compress(body.encode()))


if __name__ == "__main__":
    main()
