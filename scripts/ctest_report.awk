# Pass CTest's output through, but hold back its closing lines ("N% tests passed, ...", the list of
# failures, "Total Test time") and print before them the ten slowest tests with their times and
# the wall time of scripts/test.sh so far, so that growth is seen when it happens.
# Variables (awk -v): start = the script's start (seconds since the epoch), label = the pass's
# name, budget = the tier's wall-time budget in seconds (0: none).
function flush_summary(    i, j, n, k, t, line, now, el) {
  n = 0
  for (k in secs) { n++; names[n] = k; times[n] = secs[k] }
  # selection sort of the n recorded times, slowest first (n is a few hundred at most)
  for (i = 1; i <= n && i <= 10; i++) {
    for (j = i + 1; j <= n; j++)
      if (times[j] > times[i]) { t = times[i]; times[i] = times[j]; times[j] = t; line = names[i]; names[i] = names[j]; names[j] = line }
  }
  printf "\n[%s] the ten slowest tests:\n", label
  for (i = 1; i <= n && i <= 10; i++) printf "  %8.2f s  %s\n", times[i], names[i]
  "date +%s" | getline now
  close("date +%s")
  el = now - start
  printf "[%s] wall time of scripts/test.sh so far: %d s (%d min %02d s)\n", label, el, int(el / 60), el % 60
  if (budget > 0 && el > budget)
    printf "[%s] WARNING: over the tier's budget of %d s: move a test to --full or shorten it\n", label, budget
  printf "\n"
}
# "  3/175 Test  #12: Suite.Name ......   Passed    0.12 sec" (also Failed, Timeout, Not Run)
/^ *[0-9]+\/[0-9]+ Test +#[0-9]+: / {
  name = $0
  sub(/^ *[0-9]+\/[0-9]+ Test +#[0-9]+: /, "", name)
  sub(/ .*/, "", name)
  if (match($0, /[0-9.]+ sec/)) secs[name] = substr($0, RSTART, RLENGTH - 4) + 0
}
/% tests passed/ { held = 1 }
held { hold[++nh] = $0; next }
{ print; fflush() }
END {
  flush_summary()
  for (i = 1; i <= nh; i++) print hold[i]
}
