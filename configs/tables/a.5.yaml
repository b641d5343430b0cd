# Thesis Table A.5: Table 4.1 averaged across the tasks (mean of the task means, mean of the
# task SDs; "50.9 (20.3)" is TpTf with 1 demonstration).
table: "A.5"
title: Single-task success rate averaged across tasks, last four checkpoints (L4)
single_task: true
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [l4]
per_task: false
thesis: thesis/table-a.5.csv
