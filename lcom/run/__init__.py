"""The application: the configs (Hydra), the agent and episode loop, the run folder, and the app that
runs a batch and writes its results. Imports lcom.model and lcom.plugin."""
