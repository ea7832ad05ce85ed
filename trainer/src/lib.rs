//! PPO in burn, the reward terms, the two-phase ARS pipeline, baselines, evaluation and reports; exports policies
//! in the agent's format and pushes them to agents. Filled by the trainer issue.
