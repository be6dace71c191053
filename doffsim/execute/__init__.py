"""A plan in the full simulation: contacts, ties, 2 ms steps, and its safety near the person.

:mod:`~doffsim.execute.execution` runs a plan (:func:`execute_plan`, in
``doffsim``'s top level), :mod:`~doffsim.execute.safety` monitors contact
forces and clearances per ISO/TS 15066 body region. (Nothing is imported
here: :mod:`doffsim.plan` reads the safety report's type, and the
execution runs plans.)
"""
