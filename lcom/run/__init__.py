"""The run machinery: the interfaces plugins implement, the plugin host (pluggy), the configs (Hydra), the
agent and episode loop, and the app that runs a batch and writes its results. Imports lcom.model."""
