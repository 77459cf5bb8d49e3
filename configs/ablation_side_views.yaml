# Side views (policy.search.side_views): a candidate under verification with no unexplored
# landmark view left is seen from a new side (the cheapest free point 1.2-2.5 m from it, at
# a bearing 45 degrees from every viewpoint) before it is refuted. The headline's failure
# analysis found true beds refuted at their first sighting (Beechwood 0000: share 1.00, best
# score 0.93, 1 view; the agent stood beside it, where a level camera cannot see a bed, and
# no landmark faced it). Same 50 training episodes as configs/sweep_thresholds.yaml; the
# defaults (side_views 0) are configs/ablation_glimpse2.yaml's cognav-glimpse row.
#
#   cognav eval --config configs/ablation_side_views.yaml --workers 2 --out runs/ablation_side_views
name: ablation_side_views
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-side1, agent: cognav, engine: evidence, policy: {search: {side_views: 1}}}
  - {name: cognav-side2, agent: cognav, engine: evidence, policy: {search: {side_views: 2}}}
