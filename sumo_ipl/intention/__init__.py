"""The intention model the planner uses: state bins, the policy and safe-probability tables, the GP and its
kernel, the format of model files, and hand-made tables with a known answer (section 4 of the paper)."""
