# Google Benchmark suite: build/bin/mpog-bench
