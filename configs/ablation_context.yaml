# Contextual Search that does not circle: CogNav's failed headline episodes spent up to 488 of
# their 500 steps in CS, returning again and again to landmarks around the same related
# objects (README, Failure analysis). Variants of the defaults before
# configs/ablation_robust.yaml (spelled out, so the file gives the same lines under later
# defaults), on 50 episodes of the 25 Gibson training houses (two each, seed 1): a related
# object leads CS only until a CS goal facing it was reached (context_once), landmarks facing
# related objects count only while unexplored (context_fresh), both. The run was stopped
# after 32 episodes per variant: the four rows were within one episode of each other.
#
#   cognav eval --config configs/ablation_context.yaml --workers 2 --out runs/ablation_context
name: ablation_context
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - name: cognav
    agent: cognav
    engine: evidence
    hold_fallback: false
    policy: {give_up_after: 0, keep_confirmed: false, search: {context_vs_frontier: false}}
  - name: ctx-once
    agent: cognav
    engine: evidence
    hold_fallback: false
    policy:
      give_up_after: 0
      keep_confirmed: false
      search: {context_vs_frontier: false, context_once: true}
  - name: ctx-fresh
    agent: cognav
    engine: evidence
    hold_fallback: false
    policy:
      give_up_after: 0
      keep_confirmed: false
      search: {context_vs_frontier: false, context_fresh: true}
  - name: ctx-both
    agent: cognav
    engine: evidence
    hold_fallback: false
    policy:
      give_up_after: 0
      keep_confirmed: false
      search: {context_vs_frontier: false, context_once: true, context_fresh: true}
