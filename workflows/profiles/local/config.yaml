# Local profile: all cores of this machine, keep going past a failed packing.
cores: all
keep-going: true
rerun-incomplete: true
printshellcmds: true
latency-wait: 5
