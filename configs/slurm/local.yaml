# The single-node test cluster of scripts/slurm-cluster.sh (and any small CPU partition): one
# CPU per array task, no GPU, the cluster's default partition.
time: "01:00:00"
cpus_per_task: 1
