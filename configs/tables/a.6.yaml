# Thesis Table A.6: Table A.3 averaged across the tasks.
table: "A.6"
title: Multi-task success rate averaged across tasks, all checkpoints
kappa: [1, 10, 100]
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [all]
per_task: false
thesis: thesis/table-a.6.csv
