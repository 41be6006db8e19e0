# Build the smarig firmware for the Arduino Mega 2560 with arduino-mk (Debian packages
# arduino-core-avr, arduino-mk, gcc-avr, avr-libc; scripts/install-avr.sh installs them).
#
#   make -C firmware/arduino_mega                 # ELF and HEX in build-mega2560-2w/
#   make -C firmware/arduino_mega WIRES=3         # three-wire build in build-mega2560-3w/
#   make -C firmware/arduino_mega TX_BUFFER=64 RX_BUFFER=64 OBJDIR=/tmp/ide  # IDE-like buffers
#   make -C firmware/arduino_mega upload MONITOR_PORT=/dev/ttyACM0   # flash a board (avrdude)
#
# Outputs: $(OBJDIR)/smarig.elf and $(OBJDIR)/smarig.hex (ignored by git).

WIRES ?= 2
MAX_RATE_HZ ?= 100
# serial buffers, bytes (the Arduino IDE's default is 64 each)
TX_BUFFER ?= 256
RX_BUFFER ?= 128

ARDUINO_DIR   ?= /usr/share/arduino
ARDMK_DIR     ?= /usr/share/arduino
AVR_TOOLS_DIR ?= /usr
BOARD_TAG      = mega
BOARD_SUB      = atmega2560
MONITOR_PORT  ?= /dev/ttyACM0
MONITOR_BAUDRATE = 115200

TARGET         = smarig
LOCAL_INO_SRCS = smarig/smarig.ino
LOCAL_CPP_SRCS =
LOCAL_C_SRCS   =
ARDUINO_LIBS   =

ifeq ($(MAX_RATE_HZ),100)
OBJDIR ?= $(CURDIR)/build-mega2560-$(WIRES)w
else
OBJDIR ?= $(CURDIR)/build-mega2560-$(WIRES)w-$(MAX_RATE_HZ)hz
endif

# DECIMAL_DIG: Debian's core WString.cpp needs it with this avr-libc.
CPPFLAGS += -DDECIMAL_DIG=9 -DSMARIG_N_WIRES=$(WIRES) -DSMARIG_MAX_RATE_HZ=$(MAX_RATE_HZ) \
            -DSERIAL_TX_BUFFER_SIZE=$(TX_BUFFER) -DSERIAL_RX_BUFFER_SIZE=$(RX_BUFFER)

include $(ARDMK_DIR)/Arduino.mk
