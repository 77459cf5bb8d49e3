# Two session-15 changes to how a seen target is kept, each against the same "off" rows.
#
# map.instances.merge_same_label: an ambiguous pair of instances (overlap
# between ambiguous_overlap and what the labels need, or boxes within ambiguous_gap_m,
# 0.2 m) that no judge decides is merged when both winning labels are the same, rather than
# kept apart. The failure analysis found a toilet mapped as two instances 0.25 m apart, one
# from a sighting 2.6 m away and one from 0.5 m, neither with the detections and views to
# be confirmed; the agent left it from 0.5 m away (Shelbyville 0002, training set, timeout).
#
# policy.retry_given_up_m: an instance dropped after give_up_after failed approaches (not
# refuted for its evidence) that the confirmation rule confirms is a candidate again, once,
# when the agent stands within this distance of it (2 m, the policy's verify_radius). The
# failure analysis found a confirmed toilet given up when the route to it kept changing,
# and the agent 0.4 m from it, toilet in view, 200 steps later, searching on (Stockman 0004,
# perfect labels; 9 of CogNav's 200 perfect-label runs spent 20+ steps in Target
# Confirmation and failed).
#
# 200 training episodes (8 per house, seed 1); the "off" rows are cognav-on and
# cognav-gt-on of configs/ablation_unstick.yaml (same episodes, same defaults).
#
#   cognav eval --config configs/ablation_verify15.yaml --workers 2 --out runs/ablation_verify15
name: ablation_verify15
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
# The cognav rows set policy.retry_given_up_m to 0, as they ran (before it became 2 m).
variants:
  - {name: cognav-merge, agent: cognav, engine: evidence, map: {instances: {merge_same_label: true}}, policy: {retry_given_up_m: 0.0}}
  - {name: cognav-gt-merge, agent: cognav, engine: evidence, detector: {kind: gt}, map: {instances: {merge_same_label: true}}, policy: {retry_given_up_m: 0.0}}
  - {name: cognav-retry, agent: cognav, engine: evidence, policy: {retry_given_up_m: 2.0}}
  - {name: cognav-gt-retry, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {retry_given_up_m: 2.0}}
