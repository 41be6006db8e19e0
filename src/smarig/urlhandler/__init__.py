"""pyserial URL handlers of smarig: ``sim://`` (:mod:`.protocol_sim`) and ``avrsim://``.

pyserial finds ``protocol_<scheme>`` modules in the packages listed in
``serial.protocol_handler_packages``; importing :mod:`smarig.transport` adds
this package there, after which ``serial.serial_for_url("sim://...")`` works.
"""
