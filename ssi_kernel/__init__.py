"""The numpy-only kernel shared by the project and by both Python FMUs.

It holds what the soil FMU, the rotor-platform FMU and the rest of the project must
compute identically, once:

* :mod:`.lti`             exact stepping of LTI systems (matrix exponential, Van Loan
  maps of polynomial inputs, moments and L2 projections over a step);
* :mod:`.contract`        the soil-model JSON contract: the only loader and validator;
* :mod:`.speed`           rotor speed profiles (eq. 21 run-up, coast-down, constant, table);
* :mod:`.platform`        platform inertia (eq. 23-24) and the unbalance force (eq. 19-20);
* :mod:`.soil_stepper`    the soil model stepped exactly over a communication step;
* :mod:`.platform_stepper` the rigid platform stepped exactly over a communication step;
* :mod:`.constants`       DOF order, the paper's data and the numerical constants;
* :mod:`.errors`          the project's exception root;
* :mod:`.slavebase`       the pythonfmu slave base of both FMUs (the only module that needs
  pythonfmu; the project itself never imports it).

Every FMU built by ``cosim build-fmus`` ships this package whole and unmodified (under a
package name unique to the FMU's code, see ``cosim.fmubuild``), so its modules import
each other only relatively.  The theory is in ``docs/theory.md``, the contracts in
``docs/contracts.md``.
"""
