"""The doffing scene: Baxter, a simulated subject and a PPE item, compiled with its ids.

:mod:`~doffsim.scene.build` composes and compiles it, :mod:`~doffsim.scene.handle`
resolves every name to integer ids once, :mod:`~doffsim.scene.grasp` switches
the grasp welds, :mod:`~doffsim.scene.tasks` holds the thesis' Table 7.1 (the
robot's tools and the sites its arms hold per item) and
:mod:`~doffsim.scene.simulate` steps a model while watching MuJoCo's warnings.
"""
