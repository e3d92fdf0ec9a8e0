#!/usr/bin/env bash
# The test suite: set up if needed, then pytest over tests/. Exit code 5 (no tests collected)
# counts as a failure here: a suite that runs nothing has not passed.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
cd "$root"
set +e
python -m pytest tests "$@"
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "test.sh: pytest collected no tests" >&2
  exit 1
fi
exit "$status"
