# Failure-driven changes after the headline of session 5, on 50 episodes of the 25 Gibson
# training houses (two each, seed 1; not the comparison's). Every row spells out its
# settings, so the file gives the same lines under later defaults.
#
# before: the defaults before these changes;
# robust: three fixes for agents that stopped making progress (README, Failure analysis):
#   hold_fallback (a decision without a goal holds its fallback frontier until reached, as
#   fbe does, and may use one nearer than 1 m when none is farther), policy.give_up_after 2
#   (an instance given up twice is dropped), policy.keep_confirmed (Target Confirmation
#   keeps its instance while it stays confirmed);
# robust-cvf: robust + policy.search.context_vs_frontier (CS only when its best landmark is
#   worth more than the best frontier) - the winner (SR, then SPL) and now the defaults;
# robust-nocs: robust without Contextual Search.
#
#   cognav eval --config configs/ablation_robust.yaml --workers 2 --out runs/ablation_robust
name: ablation_robust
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
  - name: robust
    agent: cognav
    engine: evidence
    hold_fallback: true
    policy: {give_up_after: 2, keep_confirmed: true, search: {context_vs_frontier: false}}
  - name: robust-cvf
    agent: cognav
    engine: evidence
    hold_fallback: true
    policy: {give_up_after: 2, keep_confirmed: true, search: {context_vs_frontier: true}}
  - name: robust-nocs
    agent: cognav
    engine: evidence
    hold_fallback: true
    policy: {give_up_after: 2, keep_confirmed: true, enabled_states: "BS,OT,CV,TC"}
