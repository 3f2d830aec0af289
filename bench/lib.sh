# Helpers shared by the bench/*_bench.sh scripts (sourced, not run).
#   median            the median of numbers on standard input, one per line
#   seconds CMD...    runs CMD with its stdout to $bench_out and prints its wall clock, seconds
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
seconds() { local s=$EPOCHREALTIME; "$@" >"$bench_out"; "$python" -c "print($EPOCHREALTIME - $s)"; }
