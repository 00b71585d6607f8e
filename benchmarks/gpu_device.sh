#!/usr/bin/env bash
# The GPU checks of the torch backend, prepared for a device machine (one short run).
#
# The device machine has CUDA torch (2.11 when last seen), numpy, scipy,
# matplotlib, pytest and tqdm, no network, and takes at most 64 MiB of
# working tree. Its torch is used as it is (a CUDA build of torch==2.13.0
# weighs gigabytes and cannot travel); casadi and filterpy travel, casadi cut
# to its core (22 MB: the SX graphs rs3kit reads, none of its solver plugins).
#
# Here, once (needs pip and the package index of this machine):
#     bash benchmarks/gpu_device.sh pack        # writes .device/site (git-ignored)
# (.gitignore lists /.device/.) Then with the device tool, carrying .device, in
# one call of at most 8 minutes (the steps' timeouts add up to 480 s), which
# leaves a 15-minute device budget room for a shorter rerun (MAX_SIZE=262144):
#     run(command="bash benchmarks/gpu_device.sh run", carry=[".device"], timeout_s=540)
# It runs the GPU tests and every torch test on CUDA's machine, then
# benchmarks/gpu.py on the GPU (rollouts at N x M = 1024 .. 10^6, T = 100,
# against the C kernel on the machine's 16 cores; the iteration; the MPC
# step), and writes the log, gpu.json and gpu.png to $OUT. A dry run on a
# CPU: DEVICE=cpu MAX_SIZE=8192 OUT=/tmp/dry bash benchmarks/gpu_device.sh run
set -uo pipefail
cd "$(dirname "$0")/.."

case "${1:-}" in
pack)
    set -e
    rm -rf .device && mkdir -p .device/wheels .device/site
    python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
        --implementation cp --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 \
        --platform manylinux2014_x86_64 -d .device/wheels casadi filterpy
    python3 - <<'EOF'
import pathlib, zipfile
wheels = pathlib.Path(".device/wheels")
for wheel in wheels.glob("*.whl"):
    with zipfile.ZipFile(wheel) as archive:
        for name in archive.namelist():
            top, _, rest = name.partition("/")
            if top == "filterpy" or (
                top == "casadi" and "/" not in rest
                and (rest.endswith(".py") or rest in ("_casadi.so", "libcasadi.so.3.7"))
            ):
                archive.extract(name, ".device/site")
EOF
    rm -rf .device/wheels
    du -sh .device
    ;;
run)
    if [ ! -d .device/site ]; then
        echo "no .device/site: run 'bash benchmarks/gpu_device.sh pack' here and carry .device" >&2
        exit 2
    fi
    OUT="${OUT:-/tmp/rs3kit-gpu}"
    mkdir -p "$OUT"
    export PYTHONPATH="$PWD/.device/site:$PWD" PYTHONUNBUFFERED=1
    {
        nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
        python3 -c "import torch, casadi; print('torch', torch.__version__, 'cuda', torch.cuda.is_available(), 'casadi', casadi.__version__)"
        # The GPU tests, then every torch test with the GPU present (warnings
        # of this torch's own internals are not errors here).
        timeout 120 python3 -m pytest -q -p no:cacheprovider -W "ignore::DeprecationWarning" \
            -m gpu tests/compile/test_torch_gpu.py
        timeout 60 python3 -m pytest -q -p no:cacheprovider -W "ignore::DeprecationWarning" \
            tests/compile/test_torch_backend.py tests/compile/test_torch_iteration.py
        timeout 300 python3 benchmarks/gpu.py --device "${DEVICE:-cuda}" --repeat 5 \
            --max-size "${MAX_SIZE:-1000000}" --out "$OUT"
    } 2>&1 | tee "$OUT/gpu_device.log"
    ;;
*)
    echo "usage: bash benchmarks/gpu_device.sh pack|run" >&2
    exit 2
    ;;
esac
