//! A DQN in candle for tsd: Q-network, replay buffer, ε schedule, agent, the training loop of
//! Algorithm 1 and models (safetensors + metadata).
