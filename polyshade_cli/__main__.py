from polyshade_cli.cli import main

main()
