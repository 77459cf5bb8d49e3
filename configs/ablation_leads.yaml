# Partial leads (policy.search.partial_leads, accept_leads): a target-labelled instance seen
# only from its upper part (its mapped points start above the category's highest bottom in
# policy.height_limits, end below its highest top) is no candidate, but a lead the search
# looks closer at; with accept_leads, a lead seen from confirm_views distinct views becomes
# plausible. The headline's perfect-label failure analysis found a toilet mapped only at
# 0.70-0.80 m (its lower part hidden from every side) and never approached. Same 50 training
# episodes as configs/sweep_thresholds.yaml; the defaults row is cognav-w0.3 of
# configs/sweep_search.yaml.
#
#   cognav eval --config configs/ablation_leads.yaml --workers 2 --out runs/ablation_leads
name: ablation_leads
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-leads, agent: cognav, engine: evidence, policy: {search: {partial_leads: true}}}
  - {name: cognav-leads-accept, agent: cognav, engine: evidence, policy: {search: {partial_leads: true, accept_leads: true}}}
