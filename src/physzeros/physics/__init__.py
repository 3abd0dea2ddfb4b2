"""The MuJoCo side: the only home of ``import mujoco`` in the package.

Modules
-------
mjcf        load an MJCF file, choose its actuator and sensor
linearize   (M, K, b, c) of a model through MuJoCo
analysis    MJCF -> Analysis: modal model, zeros, paper view
build       ChainSpec -> mujoco.MjSpec -> MJCF text
signals     the experiment's input signals (pure numpy)
simulate    force -> displacement records in MuJoCo
transfer    models sent to a worker as MJB bytes, rebuilt there into scratch models
"""
