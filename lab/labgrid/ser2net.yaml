%YAML 1.1
---
# ser2net 4.x on the lab host (Debian: /etc/ser2net.yaml), exporting the board of env.yaml.
# telnet(rfc2217): the rig sets the line itself (SET-BAUDRATE/DATASIZE/PARITY/STOPSIZE).
# tcp(nodelay): without it ser2net's replies wait for the client's delayed ACK (Nagle), ~40 ms
#   per round trip; the paper scenario then runs at half the line rate (docs/link.md).
# /dev/serial/by-id/...: the adapter's stable name, not ttyUSBn (which moves on replug).
connection: &gyro-bench-3
  accepter: telnet(rfc2217),tcp(nodelay),3001
  connector: serialdev,/dev/serial/by-id/usb-FTDI_FT232R_USB_UART_A10K1234-if00-port0,115200n81,local
  options:
    kickolduser: false      # a second client is refused ("Port already in use"), never the running one
    max-connections: 1
