"""Reading and writing, shared by both member kinds: configs, model files and exports for other tools.

What differs between a planar and a spatial model is in its member kind's package
(:mod:`prbcas.planar.config`, :mod:`~prbcas.planar.export`, :mod:`~prbcas.planar.robot_layout`,
:mod:`~prbcas.planar.mjcf`, :mod:`~prbcas.planar.urdf` and their :mod:`prbcas.spatial` siblings);
what they share is here:

* :mod:`~prbcas.io.config_reader`, :mod:`~prbcas.io.config_sections`: reading a TOML config, the
  typed-value checks with one-line messages naming the file and key, and the sections both kinds
  read alike; :mod:`~prbcas.io.config` keeps the names of the planar config's old path;
* :mod:`~prbcas.io.export`: the JSON model file, ``.casadi`` Functions and generated C, dispatched
  on the model's kind (:mod:`~prbcas.io.kinds`); :mod:`~prbcas.io.files`: all-or-nothing writes;
* :mod:`~prbcas.io.mjcf`, :mod:`~prbcas.io.urdf`: :func:`~prbcas.io.mjcf.to_mjcf` and
  :func:`~prbcas.io.urdf.to_urdf` of either kind, on the rigid-chain layout base
  :mod:`~prbcas.io.robot_layout` (units, mass, options) and the XML parts :mod:`~prbcas.io.robot_xml`.

Nothing is imported here eagerly: the modules are imported by name, so that this package never
pulls in what it does not need.
"""
