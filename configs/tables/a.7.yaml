# Thesis Table A.7: Table 4.2 averaged across the tasks.
table: "A.7"
title: Multi-task success rate averaged across tasks, last four checkpoints (L4)
kappa: [1, 10, 100]
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [l4]
per_task: false
thesis: thesis/table-a.7.csv
