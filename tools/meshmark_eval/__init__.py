"""meshmark_eval: the robustness evaluation (attacks, metrics, the report).

``python tools/meshmark_eval --quick|--full --out DIR``. The attacks and metrics
depend only on numpy and the evaluation's libraries
(scripts/requirements-eval.txt); only the runner needs the built meshmark.
"""
