"""pyserial URL handlers of cooplift (found through ``serial.protocol_handler_packages``)."""
