"""Policies for SawyerGrasp-v0: scripted baselines (:mod:`agents.policies`), the evaluation
protocol (:mod:`agents.evaluate`) and stable-baselines3 training (:mod:`agents.train`)."""
