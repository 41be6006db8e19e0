# Builds tests/legacy's stand-in for the thesis's sketch (NOT firmware to flash).
#   make -C tests/legacy/sketch REPLY=1 WRONG_CHANNEL=0 GARBLE=0 OBJDIR=/tmp/x
REPLY ?= 0
WRONG_CHANNEL ?= 0
GARBLE ?= 0

ARDUINO_DIR   ?= /usr/share/arduino
ARDMK_DIR     ?= /usr/share/arduino
AVR_TOOLS_DIR ?= /usr
BOARD_TAG      = mega
BOARD_SUB      = atmega2560

TARGET         = thesis_sketch
LOCAL_INO_SRCS = thesis_sketch/thesis_sketch.ino
LOCAL_CPP_SRCS =
LOCAL_C_SRCS   =
ARDUINO_LIBS   =
OBJDIR ?= $(CURDIR)/build-r$(REPLY)-w$(WRONG_CHANNEL)-g$(GARBLE)

# DECIMAL_DIG: Debian's core WString.cpp needs it with this avr-libc.
CPPFLAGS += -DDECIMAL_DIG=9 -DLEGACY_REPLY=$(REPLY) -DLEGACY_WRONG_CHANNEL=$(WRONG_CHANNEL) \
            -DLEGACY_GARBLE=$(GARBLE)

include $(ARDMK_DIR)/Arduino.mk
