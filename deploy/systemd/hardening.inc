# Hardening (docs/operations.md, "Hardening": each line and why; the systemd-analyze security
# scores). One block for every mpog service unit: cmake puts deploy/systemd/hardening.inc here.
# The system user of deploy/systemd/mpog.sysusers (install-units.sh creates it): static, not
# DynamicUser=, so the DDS Security keys can be owned by it and every service of a car shares one
# UID for Fast DDS's shared-memory segments in /dev/shm.
User=mpog
Group=mpog
NoNewPrivileges=yes
# The whole file system read-only (/dev, /proc, /sys aside); the services write no files. /dev/shm
# stays writable: ProtectSystem= leaves /dev alone, PrivateDevices= bind-mounts the host's /dev/shm.
ProtectSystem=strict
ProtectHome=yes
PrivateTmp=yes
PrivateDevices=yes
ProtectKernelTunables=yes
ProtectKernelModules=yes
ProtectKernelLogs=yes
ProtectControlGroups=yes
ProtectClock=yes
ProtectHostname=yes
ProtectProc=invisible
ProcSubset=pid
PrivateMounts=yes
# DDS over UDP (AF_INET, AF_INET6), interface lists (AF_NETLINK), sd_notify (AF_UNIX), SocketCAN.
RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6 AF_NETLINK AF_CAN
# IP peers: this host, link-local, multicast (DDS discovery) and the private ranges a car's LAN uses;
# a car on other addresses adds them in a drop-in (IPAddressAllow=).
IPAddressDeny=any
IPAddressAllow=localhost link-local multicast 10.0.0.0/8 172.16.0.0/12 192.168.0.0/16
RestrictNamespaces=yes
RestrictSUIDSGID=yes
LockPersonality=yes
MemoryDenyWriteExecute=yes
# No RestrictRealtime=: the loop threads ask for SCHED_FIFO (rt_priority).
SystemCallArchitectures=native
SystemCallFilter=@system-service
SystemCallFilter=~@privileged
SystemCallErrorNumber=EPERM
RemoveIPC=yes
KeyringMode=private
# Files (Fast DDS's /dev/shm segments) for the mpog user only.
UMask=0077
# A usage or configuration error (cli/exit_codes.h, kExitUsage: cmake puts its value here) is not
# restarted: the same config would fail again.
RestartPreventExitStatus=@MPOG_EXIT_USAGE@
