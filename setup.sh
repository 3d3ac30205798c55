#!/usr/bin/env bash
# Create .venv at the repo root and install dqnlab into it with its dev extra.
# torch: the CPU build, pinned, where no torch is present (an unpinned torch pulls a multi-GB CUDA build).
# Extra extras: EXTRAS=bench ./setup.sh   (bench: Stable-Baselines3, for benchmarks/ only)
set -euo pipefail
cd "$(dirname "$0")"
PYTHON=${PYTHON:-python3}
TORCH_PIN=${TORCH_PIN:-torch==2.13.0}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
if ! .venv/bin/python -c "import torch" >/dev/null 2>&1; then
  .venv/bin/python -m pip install --quiet "$TORCH_PIN"
fi
.venv/bin/python -m pip install --quiet -e ".[dev${EXTRAS:+,$EXTRAS}]"
.venv/bin/python -c "import dqnlab, torch; print(f'dqnlab {dqnlab.__version__} with torch {torch.__version__} in .venv')"
