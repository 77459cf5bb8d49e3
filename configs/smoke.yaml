# Smoke suite: 2 generated houses x 2 episodes x {fbe, cognav}, a small camera and short
# episodes, so that it runs in seconds (tests and CI use it).
#   cognav eval --config configs/smoke.yaml --out runs/smoke
name: smoke
scenes: procedural:0:2
episodes: sample:2
seed: 0
sim:
  max_steps: 60
  camera: {width: 160, height: 120}
variants:
  - name: fbe
    agent: fbe
  - name: cognav
    agent: cognav
    engine: evidence
