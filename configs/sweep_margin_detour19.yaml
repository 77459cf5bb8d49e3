# Session 19: the planner's safety margin dropped where it closes a doorway
# (planner.margin_detour_m, off by default before this session). The failure analysis of the
# toilet episodes found targets seen early and never reached: the margin's growth (0.23 m
# in all, against the agent's 0.18 m) closed the way into a bathroom, and the planner sent
# the agent on a long way round through unknown space (Stockman 0004: 11.3 m against 2.6 m
# without the margin). With the option, a step whose path the margin lengthens by more than
# margin_detour_m metres is planned without the margin. Both agents use the same planner,
# so fbe gets the same sweep: fbe had been tuned to no margin (configs/sweep_margin.yaml, 50
# episodes), where the option does nothing, so its rows try the margin with and without it.
# Every row spells out its planner settings, so the file means the same under any defaults.
# The winners became the defaults: CogNav 0.05 m with the rule at 2 m, fbe 0.05 m without it.
# Rows "cognav-md-off", "cognav-gt-md-off", "fbe-m0" and "fbe-gt-m0" are the settings
# before session 19 (the cognav, cognav-gt, fbe and fbe-gt rows of
# configs/search_toilets18.yaml).
#
#   cognav eval --config configs/sweep_margin_detour19.yaml --workers 2 --out runs/sweep_margin_detour19
name: sweep_margin_detour19
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav-md-off
    agent: cognav
    engine: evidence
    planner: {safety_margin: 0.05, margin_detour_m: null}
  - name: cognav-md0.5
    agent: cognav
    engine: evidence
    planner: {safety_margin: 0.05, margin_detour_m: 0.5}
  - name: cognav-md1
    agent: cognav
    engine: evidence
    planner: {safety_margin: 0.05, margin_detour_m: 1.0}
  - name: cognav-md2
    agent: cognav
    engine: evidence
    planner: {safety_margin: 0.05, margin_detour_m: 2.0}
  - name: cognav-gt-md-off
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    planner: {safety_margin: 0.05, margin_detour_m: null}
  - name: cognav-gt-md0.5
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    planner: {safety_margin: 0.05, margin_detour_m: 0.5}
  - name: cognav-gt-md1
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    planner: {safety_margin: 0.05, margin_detour_m: 1.0}
  - name: cognav-gt-md2
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    planner: {safety_margin: 0.05, margin_detour_m: 2.0}
  - name: fbe-m0
    agent: fbe
    planner: {safety_margin: 0.0, margin_detour_m: null}
  - name: fbe-m05
    agent: fbe
    planner: {safety_margin: 0.05, margin_detour_m: null}
  - name: fbe-m05-md1
    agent: fbe
    planner: {safety_margin: 0.05, margin_detour_m: 1.0}
  - name: fbe-m05-md2
    agent: fbe
    planner: {safety_margin: 0.05, margin_detour_m: 2.0}
  - name: fbe-gt-m0
    agent: fbe
    detector: {kind: gt}
    planner: {safety_margin: 0.0, margin_detour_m: null}
  - name: fbe-gt-m05-md1
    agent: fbe
    detector: {kind: gt}
    planner: {safety_margin: 0.05, margin_detour_m: 1.0}
