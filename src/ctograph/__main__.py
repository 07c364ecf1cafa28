from ctograph.cli import console

console()
