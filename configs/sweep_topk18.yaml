# Session 18: how many categories related to the target lead Contextual Search
# (policy.relevant_top_k, 6), swept again on 200 training episodes. Session 12 chose 6 on
# 50 (4 tied it); session 18's analysis (configs/search_toilets18.yaml) found the noisy
# detector's CogNav spending 12,753 steps in Contextual Search on the 200 episodes against
# 7,933 with perfect labels, most on objects that were not there. Fewer related categories
# give false objects fewer ways to lead. The defaults rows are "cognav" and "cognav-gt" of
# configs/search_toilets18.yaml (same episodes and code).
#
#   cognav eval --config configs/sweep_topk18.yaml --workers 2 --out runs/sweep_topk18
name: sweep_topk18
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav-topk2
    agent: cognav
    engine: evidence
    policy: {relevant_top_k: 2}
  - name: cognav-topk3
    agent: cognav
    engine: evidence
    policy: {relevant_top_k: 3}
  - name: cognav-topk4
    agent: cognav
    engine: evidence
    policy: {relevant_top_k: 4}
  - name: cognav-gt-topk2
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    policy: {relevant_top_k: 2}
  - name: cognav-gt-topk4
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    policy: {relevant_top_k: 4}
