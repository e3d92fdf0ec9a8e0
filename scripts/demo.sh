#!/usr/bin/env bash
# The demo: set up if needed, then run config/scenarios/default.yaml end to end in lockstep,
# recorded under runs/, and print the summary.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
exec nanopos launch "${1:-default}" "${@:2}"
