"""Hardware abstraction layer: the interfaces, the drivers and the SITL behind them."""
from hal.native import check_native_build

check_native_build()
