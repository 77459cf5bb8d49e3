# The state ablation (paper Table 3): Broad Search is always on; the CogNav rows of the
# paper, in its order: BS+OT (as L3MVN), BS+CS+OT, BS+CS+OT+CV (as SG-Nav), BS+CS+OT+TC
# (as TriHelper), and all five states.
#   cognav eval --config configs/table3_states.yaml --workers 2 --out runs/table3
# With the paper's LLM engine: --set variants.<name>.engine=llm for each row, plus an llm
# section (see table1_comparison.yaml).
name: table3_states
# The Gibson maps come from the data directory ($COGNAV_DATA): run
# `cognav data fetch semexp-gibson --only train` first (add `--from DIR` for a local copy).
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 0
workers: 2
variants:
  - name: BS+OT
    agent: cognav
    states: [BS, OT]
  - name: BS+CS+OT
    agent: cognav
    states: [BS, CS, OT]
  - name: BS+CS+OT+CV
    agent: cognav
    states: [BS, CS, OT, CV]
  - name: BS+CS+OT+TC
    agent: cognav
    states: [BS, CS, OT, TC]
  - name: all
    agent: cognav
    states: [BS, CS, OT, CV, TC]
