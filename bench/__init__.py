"""Evaluation: simulated teachers, the paper's experiments (Table I, demonstrations needed), speed
benchmarks and reports with plots."""
