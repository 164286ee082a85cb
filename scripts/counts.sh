# Sourced by scripts/test.sh, scripts/stress-tests.sh and .ci/run, which all read a pytest
# summary line (or test.sh's closing line, which sums its runs in pytest's words).
# pytest_count KIND LINE: the number before KIND (passed, failed, skipped, errors) in LINE, or 0.
pytest_count() {
  local kind=$1 n
  [ "$kind" != errors ] || kind='errors?'   # pytest writes "1 error", "2 errors"
  n=$(grep -Eo "[0-9]+ $kind" <<<"$2" | head -n 1 | cut -d' ' -f1 || true)
  echo "${n:-0}"
}
