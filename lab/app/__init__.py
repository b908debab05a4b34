"""The browser lab: viser server, 3D quadrotor scene and GUI (the only package importing viser)."""
