"""On the wire: NMEA 0183 sentences, links, the simulated ship as instruments, a controller as an autopilot.

- :mod:`.nmea`: reading (through pynmea2) and writing the sentences of a heading autopilot, in SI.
- :mod:`.bus`: non-blocking line links (TCP server and client, UDP, serial) on one selector.
- :mod:`.sil`: ``adpilot sil``, the simulated ship serving its instruments and taking orders.
- :mod:`.autopilot`: ``adpilot autopilot``, any controller steering from the wire, with a watchdog.

docs/wire.md shows how to connect a chart plotter and how to run the autopilot on a boat.
"""

from .autopilot import Autopilot, AutopilotConfig
from .bus import Bus, Endpoint, parse_endpoint
from .sil import SilConfig, SilShip

__all__ = ["Autopilot", "AutopilotConfig", "Bus", "Endpoint", "SilConfig", "SilShip", "parse_endpoint"]
