# Thesis Table A.4: Table A.2 averaged across the tasks (mean of the task means, mean of the
# task SDs).
table: "A.4"
title: Single-task success rate averaged across tasks, all checkpoints
single_task: true
models: [tptf, sptptf, transporter]
demos: [1, 10, 100, 1000]
aggregates: [all]
per_task: false
thesis: thesis/table-a.4.csv
