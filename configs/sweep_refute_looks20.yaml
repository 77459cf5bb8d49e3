# Session 20: refutations without evidence against the candidate (policy.refute_looks, off
# before this session). The failure analysis of Shelbyville 0002 (training, toilet, noisy
# detector) found the toilet refuted after a close look in which it was never in the
# camera (a wall between): its mapped voxels were hidden by the depth image in every frame
# of the 32 steps of verification. Its close detections later fused into the refuted
# instance, and the agent searched on until the time ran out. With refute_looks N, the map
# records the frames in which a target instance was in view (its voxels unhidden by depth,
# at least 32 x 32 pixels), and a refutation for want of evidence is final only after N
# such frames since its verification began; before that it is for now, and the next
# detection makes it a candidate again (once). (A first version counted only frames with
# no detection of the target on it; with the noisy detector almost every look has one, and
# it changed one episode in 90 before I stopped it.)
# The rows without refute_looks are the defaults' rows cognav-md2 and cognav-gt-md2 of
# configs/sweep_margin_detour19.yaml (same episodes, same code paths with the option off).
#
#   cognav eval --config configs/sweep_refute_looks20.yaml --workers 2 --out runs/sweep_refute_looks20
name: sweep_refute_looks20
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-rl1, agent: cognav, engine: evidence, policy: {refute_looks: 1}}
  - {name: cognav-rl3, agent: cognav, engine: evidence, policy: {refute_looks: 3}}
  - {name: cognav-rl6, agent: cognav, engine: evidence, policy: {refute_looks: 6}}
  - {name: cognav-gt-rl1, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {refute_looks: 1}}
  - {name: cognav-gt-rl3, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {refute_looks: 3}}
  - {name: cognav-gt-rl6, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {refute_looks: 6}}
