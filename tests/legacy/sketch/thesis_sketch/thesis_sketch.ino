// A sketch that behaves as the thesis's bench sketch does, written for smarig's
// tests (tests/legacy): it is NOT firmware to flash on a rig. smarig's own
// firmware is firmware/arduino_mega.
//
// What it reproduces, on purpose:
//  - PWM on pins 3, 4, 5; channel i's taps on A[i], A[i+3], A[i+6];
//    displacement on A15, load on A11;
//  - tap accumulators that are never cleared: each pass adds three readings and
//    divides by 3, so a printed tap is (previous printed + three readings) / 3;
//  - the command string echoed as it came, commas included, as one field;
//  - every received byte that is not a comma taken as a digit;
//  - delay(2) after each byte read, delay(10) at the end of a pass.
// Build switches (make CPPFLAGS+=...):
//  - LEGACY_REPLY=1: the whole pass sits inside while (Serial.available()):
//    silent until a command, then one line per command ("reply" reading);
//    0: a line every pass ("stream" reading);
//  - LEGACY_WRONG_CHANNEL=1: channel i's taps are read from channel i+1's
//    inputs (a sketch printing another channel's data);
//  - LEGACY_GARBLE=1: every other line starts with a stray "x;" (mostly bad lines).

#ifndef LEGACY_REPLY
#define LEGACY_REPLY 0
#endif
#ifndef LEGACY_WRONG_CHANNEL
#define LEGACY_WRONG_CHANNEL 0
#endif
#ifndef LEGACY_GARBLE
#define LEGACY_GARBLE 0
#endif

const int pwmPin[3] = {3, 4, 5};
String comdata = "";
int numdata[3] = {0, 0, 0};
long x[3] = {0, 0, 0};
long y[3] = {0, 0, 0};
long z[3] = {0, 0, 0};
unsigned long passes = 0;

void setup() {
  Serial.begin(115200);
  for (int i = 0; i < 3; i++) {
    pinMode(pwmPin[i], OUTPUT);
    analogWrite(pwmPin[i], 0);
  }
}

static void onePass() {
  while (Serial.available() > 0) {
    comdata += char(Serial.read());
    delay(2);
  }
  if (comdata.length() > 0) {
    int j = 0;
    for (int k = 0; k < 3; k++) numdata[k] = 0;
    for (unsigned int i = 0; i < comdata.length(); i++) {
      if (comdata[i] == ',') {
        j++;
      } else if (j < 3) {  // the original writes past numdata[2] here; kept in bounds
        numdata[j] = numdata[j] * 10 + (comdata[i] - '0');
      }
    }
  }
  for (int i = 0; i < 3; i++) {
    int a = LEGACY_WRONG_CHANNEL ? (i + 1) % 3 : i;
    digitalWrite(pwmPin[i], HIGH);
    for (int r = 0; r < 3; r++) {
      x[i] += analogRead(a);
      y[i] += analogRead(a + 3);
      z[i] += analogRead(a + 6);
    }
    x[i] /= 3;
    y[i] /= 3;
    z[i] /= 3;
    analogWrite(pwmPin[i], numdata[i]);
  }
  int disp = analogRead(A15);
  int load = analogRead(A11);
  if (LEGACY_GARBLE && (++passes & 1)) Serial.print("x;");
  Serial.print(x[0]); Serial.print(",");
  Serial.print(y[0]); Serial.print(",");
  Serial.print(z[0]); Serial.print(",");
  Serial.print(millis()); Serial.print(",");
  Serial.print(disp); Serial.print(",");
  Serial.print(x[1]); Serial.print(",");
  Serial.print(y[1]); Serial.print(",");
  Serial.print(z[1]); Serial.print(",");
  Serial.print(x[2]); Serial.print(",");
  Serial.print(y[2]); Serial.print(",");
  Serial.print(z[2]); Serial.print(",");
  Serial.print(comdata); Serial.print(",");
  Serial.println(load);
  comdata = "";
  delay(10);
}

void loop() {
#if LEGACY_REPLY
  while (Serial.available() > 0) {
    onePass();
  }
#else
  onePass();
#endif
}
