from handeye_cli.cli.app import main

main()
