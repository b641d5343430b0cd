# A GPU cluster for the paper scale: one GPU and 8 CPUs per run. A 40 000-iteration run with
# its 40 evaluations must fit the time limit; a preempted or timed-out task that is requeued
# resumes from its last checkpoint. Set partition and account to your cluster's.
partition: gpu
time: "2-00:00:00"
gpus: 1
cpus_per_task: 8
mem: 32G
# account: my-project
max_parallel: 32
