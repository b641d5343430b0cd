# Thesis Table 4.4: the model-size ablation: every model with 1 000 demonstrations, multi-task
# (each κ) and single-task, averaged across the tasks, over all and over the last four
# checkpoints. Reads the 1 000-demo runs of Tables 4.1 and 4.2, plus TpTf-xs's.
table: "4.4"
title: Model size against success rate across tasks, 1 000 demonstrations
single_task: true
kappa: [1, 10, 100]
models: [tptf, tptf-xs, sptptf, transporter]
demos: [1000]
aggregates: [all, l4]
per_task: false
thesis: thesis/table-4.4.csv
